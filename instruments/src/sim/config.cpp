#include "hb/sim/config.hpp"

#include <algorithm>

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

 private:
  const std::string& file_;
};

}  // namespace

SimConfig sim_config_from_json(const json& j, const std::string& file, const std::string& where) {
  const Parser p(file);
  SimConfig config;
  p.require_object(j, where);
  p.refuse_unknown(j, where, {"seed", "sensor", "coil"});
  if (j.contains("seed")) {
    if (!j["seed"].is_number_unsigned()) p.fail(where + ".seed", "must be an unsigned integer");
    config.seed = j["seed"].get<std::uint64_t>();
  }
  if (j.contains("sensor")) p.sensor(j["sensor"], where + ".sensor", config.sensor);
  if (j.contains("coil")) p.coil(j["coil"], where + ".coil", config.coil);
  return config;
}

}  // namespace hb::sim
