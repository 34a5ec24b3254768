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
  BenchConfig config;
  if (!path) return config;
  const std::string text = read_file_text(*path);
  nlohmann::json j;
  try {
    j = nlohmann::json::parse(text);
  } catch (const nlohmann::json::parse_error& e) {
    throw UsageError(*path + ": (document): malformed JSON: " + e.what());
  }
  if (!j.is_object()) throw UsageError(*path + ": (document): must be an object");
  for (const auto& [key, value] : j.items()) {
    if (key == "coil") {
      config.coil = string_key(j, "coil", *path);
    } else if (key == "magnetometer") {
      config.magnetometer = string_key(j, "magnetometer", *path);
    } else if (key == "power") {
      config.power = string_key(j, "power", *path);
      if (config.power != "sim" && config.power != "coil-relay" && config.power != "none")
        throw UsageError(*path + ": power: must be \"sim\", \"coil-relay\" or \"none\"");
    } else if (key == "sim") {
      try {
        config.sim = sim::sim_config_from_json(value, *path, "sim");
      } catch (const sim::ConfigError& e) {
        throw UsageError(e.what());
      }
    } else {
      throw UsageError(*path + ": " + key + ": unknown key");
    }
  }
  config.raw = j;
  return config;
}

}  // namespace hb::bench
