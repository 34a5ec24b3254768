#include "hb/instruments/chamber.hpp"

#include <iterator>

namespace hb::instruments {

std::string describe_chamber_alarms(std::uint16_t alarms) {
  // In bit order of ChamberAlarm.
  static constexpr const char* kNames[] = {"high limit", "low limit", "probe break",
                                           "door open",  "deviation", "refrigeration"};
  std::string out;
  for (unsigned bit = 0; bit < 16; ++bit) {
    if (!(alarms & (1u << bit))) continue;
    if (!out.empty()) out += ", ";
    out += bit < std::size(kNames) ? kNames[bit] : "bit " + std::to_string(bit);
  }
  return out.empty() ? "none" : out;
}

}  // namespace hb::instruments
