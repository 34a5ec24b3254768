#include "hb/instruments/sensor_catalog.hpp"

#include <algorithm>
#include <cmath>

namespace hb::instruments {

namespace {
constexpr std::array<const SensorModelFacts*, 1> kModels{&kHmr2300};
}  // namespace

bool SensorModelFacts::offers_rate(double rate_sps) const {
  return std::any_of(rates_sps.begin(), rates_sps.end(),
                     [&](int r) { return static_cast<double>(r) == rate_sps; });
}

bool SensorModelFacts::offers_baud(int baud) const {
  return std::find(bauds.begin(), bauds.end(), baud) != bauds.end();
}

std::string SensorModelFacts::rates_text() const {
  std::string out;
  for (int r : rates_sps) out += (out.empty() ? "" : ", ") + std::to_string(r);
  return out;
}

std::string SensorModelFacts::bauds_text() const {
  std::string out;
  for (std::size_t i = 0; i < bauds.size(); ++i)
    out += (i == 0 ? "" : i + 1 == bauds.size() ? " or " : ", ") + std::to_string(bauds[i]);
  return out;
}

int SensorModelFacts::max_rate_sps(OutputFormat format, int baud) const {
  for (const auto& l : link_limits)
    if (l.format == format && l.baud == baud) return l.max_rate_sps;
  return 0;
}

int SensorModelFacts::max_rate_sps(OutputFormat format) const {
  int best = 0;
  for (const auto& l : link_limits)
    if (l.format == format) best = std::max(best, l.max_rate_sps);
  return best;
}

const SensorModelFacts* find_sensor_model(std::string_view name) {
  for (const SensorModelFacts* m : kModels)
    if (std::find(m->names.begin(), m->names.end(), name) != m->names.end()) return m;
  return nullptr;
}

std::string known_sensor_models() {
  std::string out;
  for (const SensorModelFacts* m : kModels)
    for (std::string_view n : m->names) out += (out.empty() ? "" : ", ") + std::string(n);
  return out;
}

}  // namespace hb::instruments
