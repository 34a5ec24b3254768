#include "hb/sim/sim_config.hpp"

#include <algorithm>
#include <limits>

#include "hb/common/json_reader.hpp"

namespace hb::sim {

namespace {

using common::Bound;
using common::JsonReader;

constexpr auto kAny = std::numeric_limits<std::uint64_t>::max();

Vec3 vec3(const JsonReader& j) { return j.vec3(); }
Mat3 mat3(const JsonReader& j) { return j.mat3(); }

// A time in seconds: >= 0 for when a fault starts, > 0 for how long it lasts.
double seconds(const JsonReader& j, bool zero_allowed) {
  return j.number(zero_allowed ? Bound::non_negative : Bound::positive);
}

void read_sensor(const JsonReader& j, SensorTruth& s) {
  j.object({"serial", "B0_nT", "b_ij_nT", "b_nT", "A", "noise_nT", "session_sigma_nT", "quantize",
            "tempco"});
  if (j.has("b_ij_nT") && j.has("b_nT")) j.fail("give b_ij_nT or b_nT, not both");
  if (const auto v = j.get("serial")) s.serial = v->string(true);
  if (const auto v = j.get("B0_nT")) s.B0_nT = vec3(*v);
  if (const auto v = j.get("b_ij_nT")) s.b_ij_nT = mat3(*v);
  if (const auto v = j.get("b_nT")) {
    // The paper prints only the row sums b_i; split them evenly over the input axes.
    const Vec3 b = vec3(*v);
    for (std::size_t i = 0; i < 3; ++i) s.b_ij_nT[i].fill(b[i] / 3.0);
  }
  if (const auto v = j.get("A")) s.A = mat3(*v);
  if (const auto v = j.get("noise_nT")) s.noise_nT = v->number(Bound::non_negative);
  if (const auto v = j.get("session_sigma_nT")) s.session_sigma_nT = v->number(Bound::non_negative);
  if (const auto v = j.get("quantize")) s.quantize = v->boolean();
  if (const auto v = j.get("tempco")) {
    v->object({"offset_nT_per_C", "scale_ppm_per_C", "T_ref_C"});
    if (const auto o = v->get("offset_nT_per_C")) s.tempco.offset_nT_per_C = vec3(*o);
    if (const auto o = v->get("scale_ppm_per_C")) s.tempco.scale_ppm_per_C = vec3(*o);
    if (const auto o = v->get("T_ref_C")) s.tempco.T_ref_C = o->number();
  }
}

void read_chamber(const JsonReader& j, ChamberParams& c) {
  j.object(
      {"serial", "tau_s", "dut_tau_s", "ambient_C", "noise_C", "min_C", "max_C", "ramp_C_per_min"});
  if (const auto v = j.get("serial")) c.serial = v->string(true);
  if (const auto v = j.get("tau_s")) c.tau_s = v->number(Bound::positive);
  if (const auto v = j.get("dut_tau_s")) c.dut_tau_s = v->number(Bound::positive);
  if (const auto v = j.get("ambient_C")) c.ambient_C = v->number();
  if (const auto v = j.get("noise_C")) c.noise_C = v->number(Bound::non_negative);
  if (const auto v = j.get("min_C")) c.min_C = v->number();
  if (const auto v = j.get("max_C")) c.max_C = v->number();
  if (c.min_C >= c.max_C) j.fail("min_C must be below max_C");
  if (c.ambient_C < c.min_C || c.ambient_C > c.max_C) j.fail("ambient_C must lie in min_C..max_C");
  if (const auto v = j.get("ramp_C_per_min")) c.ramp_C_per_min = v->number(Bound::non_negative);
}

void read_coil(const JsonReader& j, CoilParams& c) {
  j.object({"tau_s", "noise_nT"});
  if (const auto v = j.get("tau_s")) c.tau_s = v->number(Bound::positive);
  if (const auto v = j.get("noise_nT")) c.noise_nT = v->number(Bound::non_negative);
}

void read_cage(const JsonReader& j, CageTruth& c) {
  j.object({"coil_matrix_nT_per_A", "ambient_nT", "tau_s", "resistance_ohm", "current_noise_A",
            "ambient_drift"});
  if (const auto v = j.get("coil_matrix_nT_per_A")) c.coil_matrix_nT_per_A = mat3(*v);
  if (const auto v = j.get("ambient_nT")) c.ambient_nT = vec3(*v);
  if (const auto v = j.get("tau_s")) c.tau_s = v->number(Bound::positive);
  if (const auto v = j.get("resistance_ohm")) c.resistance_ohm = v->number(Bound::positive);
  if (const auto v = j.get("current_noise_A")) c.current_noise_A = v->number(Bound::non_negative);
  if (const auto d = j.get("ambient_drift")) {
    d->object({"swing_nT", "period_s", "noise_nT"});
    if (const auto v = d->get("swing_nT")) c.drift_swing_nT = v->vec3(Bound::non_negative);
    if (const auto v = d->get("period_s")) c.drift_period_s = v->number(Bound::positive);
    if (const auto v = d->get("noise_nT")) c.drift_noise_nT = v->number(Bound::non_negative);
  }
}

void read_reference(const JsonReader& j, ReferenceTruth& r) {
  j.object({"serial", "noise_nT", "offset_nT", "scale_error_rel"});
  if (const auto v = j.get("serial")) r.serial = v->string(true);
  if (const auto v = j.get("noise_nT")) r.noise_nT = v->number(Bound::non_negative);
  if (const auto v = j.get("offset_nT")) r.offset_nT = vec3(*v);
  if (const auto v = j.get("scale_error_rel")) r.scale_error_rel = vec3(*v);
}

FaultSpec read_fault(const JsonReader& j) {
  if (!j.is_object()) j.object({});
  const std::string name = j.at("fault").string();
  const auto kind = fault_kind_from_string(name);
  if (!kind) {
    std::string known;
    for (const FaultKind k : all_fault_kinds())
      known += (known.empty() ? "" : ", ") + std::string(to_string(k));
    j.at("fault").fail("unknown fault '" + name + "' (" + known + ")");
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
  // Which keys a fault takes depends on the fault, so the message lists them.
  for (const auto& item : j.json().items()) {
    if (std::find(keys.begin(), keys.end(), item.key()) == keys.end()) {
      std::string list;
      for (const auto& k : keys) list += (list.empty() ? "" : ", ") + k;
      j.fail("unknown key '" + item.key() + "' for " + name + " (" + list + ")");
    }
  }
  if (j.has("at_request") == j.has("at_s")) j.fail("give exactly one trigger: at_request or at_s");
  if (const auto v = j.get("at_request")) f.at_request = v->integer(1, kAny);
  if (const auto v = j.get("at_s")) f.at_s = seconds(*v, true);
  if (const auto v = j.get("count")) f.count = v->integer(1, kAny);
  if (const auto v = j.get("for_s")) f.for_s = seconds(*v, false);
  if (required != nullptr && !j.has(required))
    j.fail("missing key '" + std::string(required) + "' for " + name);
  if (const auto v = j.get("bits")) f.bits = static_cast<std::uint16_t>(v->integer(1, 0xFFFF));
  if (const auto v = j.get("delay_ms")) f.delay_ms = static_cast<int>(v->integer(1, 60000));
  // Modbus exception codes 01-0B (application protocol v1.1b3, §7); libmodbus reports
  // any other as a bad exception, not as the code.
  if (const auto v = j.get("code")) f.code = static_cast<int>(v->integer(1, 11));
  if (const auto v = j.get("bytes")) f.bytes = v->string(true);
  return f;
}

}  // namespace

SimConfig sim_config_from_json(const common::Json& json, const std::string& file,
                               const std::string& where) {
  const JsonReader j(json, file, where);
  j.object({"seed", "sensor", "coil", "cage", "reference", "chamber", "faults"});
  SimConfig config;
  if (const auto v = j.get("seed")) config.seed = v->integer(0, kAny);
  if (const auto v = j.get("sensor")) read_sensor(*v, config.sensor);
  if (const auto v = j.get("coil")) read_coil(*v, config.coil);
  if (const auto v = j.get("cage")) read_cage(*v, config.cage);
  if (const auto v = j.get("reference")) read_reference(*v, config.reference);
  if (const auto v = j.get("chamber")) read_chamber(*v, config.chamber);
  if (const auto v = j.get("faults")) {
    const std::size_t n = v->array(false);
    for (std::size_t i = 0; i < n; ++i) config.faults.push_back(read_fault((*v)[i]));
  }
  return config;
}

}  // namespace hb::sim
