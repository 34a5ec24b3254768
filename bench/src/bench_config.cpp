#include "bench_config.hpp"

#include "errors.hpp"
#include "hb/sim/config.hpp"
#include "util.hpp"

namespace hb::bench {

namespace {

std::string string_key(const nlohmann::json& j, const char* key, const std::string& file) {
  const auto& v = j.at(key);
  if (!v.is_string()) throw UsageError(file + ": " + key + ": must be a string");
  return v.get<std::string>();
}

}  // namespace

BenchConfig load_bench_config(const std::optional<std::string>& path) {
  if (!path) return BenchConfig{};
  const std::string text = read_file_text(*path);
  nlohmann::json j;
  try {
    j = nlohmann::json::parse(text);
  } catch (const nlohmann::json::exception& e) {  // parse_error, or out_of_range for 1e400
    throw UsageError(*path + ": (document): malformed JSON: " + e.what());
  }
  return bench_config_from_json(j, *path);
}

BenchConfig bench_config_from_json(const nlohmann::json& j, const std::string& where) {
  BenchConfig config;
  if (!j.is_object()) throw UsageError(where + ": (document): must be an object");
  for (const auto& [key, value] : j.items()) {
    if (key == "coil") {
      config.coil = string_key(j, "coil", where);
    } else if (key == "magnetometer") {
      config.magnetometer = string_key(j, "magnetometer", where);
    } else if (key == "power") {
      config.power = string_key(j, "power", where);
      if (config.power != "sim" && config.power != "coil-relay" && config.power != "none")
        throw UsageError(where + ": power: must be \"sim\", \"coil-relay\" or \"none\"");
    } else if (key == "sim") {
      try {
        config.sim = sim::sim_config_from_json(value, where, "sim");
      } catch (const sim::ConfigError& e) {
        throw UsageError(e.what());
      }
    } else {
      throw UsageError(where + ": " + key + ": unknown key");
    }
  }
  config.raw = j;
  return config;
}

}  // namespace hb::bench
