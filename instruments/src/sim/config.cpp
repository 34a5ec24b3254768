#include "hb/sim/config.hpp"

#include <algorithm>
#include <cmath>
#include <limits>

#include <nlohmann/json.hpp>

namespace hb::sim {

namespace {

using nlohmann::json;

class Parser {
 public:
  explicit Parser(const std::string& file) : file_(file) {}

  [[noreturn]] void fail(const std::string& path, const std::string& why) const {
    throw ConfigError(file_ + ": " + path + ": " + why);
  }

  void require_object(const json& j, const std::string& path) const {
    if (!j.is_object()) fail(path, "must be an object");
  }

  void refuse_unknown(const json& j, const std::string& path,
                      std::initializer_list<const char*> known) const {
    for (const auto& item : j.items()) {
      if (std::find_if(known.begin(), known.end(),
                       [&](const char* k) { return item.key() == k; }) == known.end()) {
        fail(path + "." + item.key(), "unknown key");
      }
    }
  }

  double number(const json& j, const std::string& path) const {
    if (!j.is_number()) fail(path, "must be a number");
    return j.get<double>();
  }

  double non_negative(const json& j, const std::string& path) const {
    const double x = number(j, path);
    if (x < 0.0) fail(path, "must be >= 0");
    return x;
  }

  Vec3 vec3(const json& j, const std::string& path) const {
    if (!j.is_array() || j.size() != 3) fail(path, "must be an array of 3 numbers");
    Vec3 v{};
    for (std::size_t i = 0; i < 3; ++i) v[i] = number(j[i], path + "[" + std::to_string(i) + "]");
    return v;
  }

  Mat3 mat3(const json& j, const std::string& path) const {
    if (!j.is_array() || j.size() != 3) fail(path, "must be a 3x3 array of numbers");
    Mat3 m{};
    for (std::size_t i = 0; i < 3; ++i) {
      const std::string row = path + "[" + std::to_string(i) + "]";
      if (!j[i].is_array() || j[i].size() != 3) fail(row, "must be an array of 3 numbers");
      for (std::size_t k = 0; k < 3; ++k) {
        m[i][k] = number(j[i][k], row + "[" + std::to_string(k) + "]");
      }
    }
    return m;
  }

  void sensor(const json& j, const std::string& path, SensorTruth& s) const {
    require_object(j, path);
    refuse_unknown(
        j, path,
        {"serial", "B0_nT", "b_ij_nT", "b_nT", "A", "noise_nT", "session_sigma_nT", "quantize"});
    if (j.contains("b_ij_nT") && j.contains("b_nT")) {
      fail(path, "give b_ij_nT or b_nT, not both");
    }
    if (j.contains("serial")) {
      const auto& v = j["serial"];
      if (!v.is_string() || v.get<std::string>().empty()) {
        fail(path + ".serial", "must be a non-empty string");
      }
      s.serial = v.get<std::string>();
    }
    if (j.contains("B0_nT")) s.B0_nT = vec3(j["B0_nT"], path + ".B0_nT");
    if (j.contains("b_ij_nT")) s.b_ij_nT = mat3(j["b_ij_nT"], path + ".b_ij_nT");
    if (j.contains("b_nT")) {
      // The paper prints only the row sums b_i; split them evenly over the input axes.
      const Vec3 b = vec3(j["b_nT"], path + ".b_nT");
      for (std::size_t i = 0; i < 3; ++i) s.b_ij_nT[i].fill(b[i] / 3.0);
    }
    if (j.contains("A")) s.A = mat3(j["A"], path + ".A");
    if (j.contains("noise_nT")) s.noise_nT = non_negative(j["noise_nT"], path + ".noise_nT");
    if (j.contains("session_sigma_nT")) {
      s.session_sigma_nT = non_negative(j["session_sigma_nT"], path + ".session_sigma_nT");
    }
    if (j.contains("quantize")) {
      if (!j["quantize"].is_boolean()) fail(path + ".quantize", "must be true or false");
      s.quantize = j["quantize"].get<bool>();
    }
  }

  void coil(const json& j, const std::string& path, CoilParams& c) const {
    require_object(j, path);
    refuse_unknown(j, path, {"tau_s", "noise_nT"});
    if (j.contains("tau_s")) {
      c.tau_s = number(j["tau_s"], path + ".tau_s");
      if (!(c.tau_s > 0.0)) fail(path + ".tau_s", "must be > 0");
    }
    if (j.contains("noise_nT")) c.noise_nT = non_negative(j["noise_nT"], path + ".noise_nT");
  }

  // An integer in [lo, hi]; nlohmann keeps 3 and 3.0 apart, so 3.0 is refused.
  std::uint64_t integer(const json& j, const std::string& path, std::uint64_t lo,
                        std::uint64_t hi) const {
    const std::string range =
        "must be an integer " + std::to_string(lo) +
        (hi == std::numeric_limits<std::uint64_t>::max() ? " or more" : "-" + std::to_string(hi));
    if (!j.is_number_unsigned()) fail(path, range);
    const auto v = j.get<std::uint64_t>();
    if (v < lo || v > hi) fail(path, range);
    return v;
  }

  double seconds(const json& j, const std::string& path, bool zero_allowed) const {
    const double x = number(j, path);
    if (!std::isfinite(x) || x < 0.0 || (!zero_allowed && x == 0.0)) {
      fail(path, zero_allowed ? "must be a finite number >= 0" : "must be a finite number > 0");
    }
    return x;
  }

  FaultSpec fault(const json& j, const std::string& path) const {
    require_object(j, path);
    if (!j.contains("fault")) fail(path, "missing key 'fault'");
    if (!j["fault"].is_string()) fail(path + ".fault", "must be a string");
    const std::string name = j["fault"].get<std::string>();
    const auto kind = fault_kind_from_string(name);
    if (!kind) {
      std::string known;
      for (const FaultKind k : all_fault_kinds())
        known += (known.empty() ? "" : ", ") + std::string(to_string(k));
      fail(path + ".fault", "unknown fault '" + name + "' (" + known + ")");
    }
    FaultSpec f;
    f.kind = *kind;
    std::vector<std::string> keys{"fault", "at_request", "at_s"};
    if (takes_count(f.kind)) keys.emplace_back("count");
    if (takes_duration(f.kind)) keys.emplace_back("for_s");
    const char* required = nullptr;
    switch (f.kind) {
      case FaultKind::latch_fault:
        required = "bits";
        break;
      case FaultKind::late_reply:
        required = "delay_ms";
        break;
      case FaultKind::modbus_exception:
        required = "code";
        break;
      case FaultKind::sensor_garbage:
        required = "bytes";
        break;
      default:
        break;
    }
    if (required != nullptr) keys.emplace_back(required);
    for (const auto& item : j.items()) {
      if (std::find(keys.begin(), keys.end(), item.key()) == keys.end()) {
        std::string list;
        for (const auto& k : keys) list += (list.empty() ? "" : ", ") + k;
        fail(path + "." + item.key(), "unknown key for " + name + " (" + list + ")");
      }
    }
    if (j.contains("at_request") == j.contains("at_s")) {
      fail(path, "give exactly one trigger: at_request or at_s");
    }
    constexpr auto kAny = std::numeric_limits<std::uint64_t>::max();
    if (j.contains("at_request"))
      f.at_request = integer(j["at_request"], path + ".at_request", 1, kAny);
    if (j.contains("at_s")) f.at_s = seconds(j["at_s"], path + ".at_s", true);
    if (j.contains("count")) f.count = integer(j["count"], path + ".count", 1, kAny);
    if (j.contains("for_s")) f.for_s = seconds(j["for_s"], path + ".for_s", false);
    if (required != nullptr && !j.contains(required)) {
      fail(path, "missing key '" + std::string(required) + "' for " + name);
    }
    if (j.contains("bits")) {
      f.bits = static_cast<std::uint16_t>(integer(j["bits"], path + ".bits", 1, 0xFFFF));
    }
    if (j.contains("delay_ms")) {
      f.delay_ms = static_cast<int>(integer(j["delay_ms"], path + ".delay_ms", 1, 60000));
    }
    // Modbus exception codes 01-0B (application protocol v1.1b3, §7); libmodbus reports
    // any other as a bad exception, not as the code.
    if (j.contains("code")) f.code = static_cast<int>(integer(j["code"], path + ".code", 1, 11));
    if (j.contains("bytes")) {
      if (!j["bytes"].is_string() || j["bytes"].get<std::string>().empty()) {
        fail(path + ".bytes", "must be a non-empty string");
      }
      f.bytes = j["bytes"].get<std::string>();
    }
    return f;
  }

  std::vector<FaultSpec> faults(const json& j, const std::string& path) const {
    if (!j.is_array()) fail(path, "must be an array of faults");
    std::vector<FaultSpec> out;
    for (std::size_t i = 0; i < j.size(); ++i) {
      out.push_back(fault(j[i], path + "[" + std::to_string(i) + "]"));
    }
    return out;
  }

 private:
  const std::string& file_;
};

}  // namespace

SimConfig sim_config_from_json(const json& j, const std::string& file, const std::string& where) {
  const Parser p(file);
  SimConfig config;
  p.require_object(j, where);
  p.refuse_unknown(j, where, {"seed", "sensor", "coil", "faults"});
  if (j.contains("seed")) {
    if (!j["seed"].is_number_unsigned()) p.fail(where + ".seed", "must be an unsigned integer");
    config.seed = j["seed"].get<std::uint64_t>();
  }
  if (j.contains("sensor")) p.sensor(j["sensor"], where + ".sensor", config.sensor);
  if (j.contains("coil")) p.coil(j["coil"], where + ".coil", config.coil);
  if (j.contains("faults")) config.faults = p.faults(j["faults"], where + ".faults");
  return config;
}

}  // namespace hb::sim
