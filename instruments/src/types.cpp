#include "hb/instruments/coil_controller.hpp"
#include "hb/instruments/magnetometer.hpp"

namespace hb::instruments {

std::string describe_faults(std::uint16_t faults) {
  static constexpr const char* kNames[] = {
      "overcurrent x",         "overcurrent y",  "overcurrent z",
      "over-temperature",      "interlock open", "watchdog",
      "setpoint out of range", "supply comms",   "open coil"};
  std::string out;
  for (unsigned bit = 0; bit < 16; ++bit) {
    if (!(faults & (1u << bit))) continue;
    if (!out.empty()) out += ", ";
    out += bit < std::size(kNames) ? kNames[bit] : "bit " + std::to_string(bit);
  }
  return out.empty() ? "none" : out;
}

const char* to_string(OutputFormat f) { return f == OutputFormat::ascii ? "ascii" : "binary"; }

}  // namespace hb::instruments
