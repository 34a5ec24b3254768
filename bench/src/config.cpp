#include "hb/bench/config.hpp"

#include "hb/bench/errors.hpp"
#include "hb/bench/instrument_factory.hpp"

namespace hb::bench {

common::Json BenchConfig::to_json() const {
  common::Json j = {{"coil", coil}, {"magnetometer", magnetometer}, {"power", power}};
  if (!sim.empty()) j["sim"] = sim;
  if (station != Station{}) j["station"] = bench::to_json(station);
  return j;
}

BenchConfig load_bench_config(const std::optional<std::string>& path) {
  if (!path) return BenchConfig{};
  try {
    return bench_config_from_json(common::parse_json(common::read_text_file(*path), *path), *path);
  } catch (const common::JsonError& e) {
    throw InputError(e.what());
  }
}

BenchConfig bench_config_from_json(const common::Json& j, const std::string& where) {
  BenchConfig config;
  config.source = where;
  try {
    const common::JsonReader r(j, where);
    r.object({"coil", "magnetometer", "power", "sim", "station"});
    if (const auto v = r.get("coil")) config.coil = v->string(true);
    if (const auto v = r.get("magnetometer")) config.magnetometer = v->string(true);
    if (const auto v = r.get("power")) config.power = v->choice({"sim", "coil-relay", "none"});
    if (const auto v = r.get("sim")) config.sim = v->json();
    if (const auto v = r.get("station")) config.station = station_from_json(*v);
  } catch (const common::JsonError& e) {
    throw InputError(e.what());
  }
  check_instrument_settings(config);
  return config;
}

}  // namespace hb::bench
