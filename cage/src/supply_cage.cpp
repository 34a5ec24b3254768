#include "hb/cage/supply_cage.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <stdexcept>

namespace hb::cage {

namespace {

using instruments::InstrumentError;

constexpr const char* kName = "supply cage";
constexpr const char* kAxis[] = {"x", "y", "z"};

std::string number_text(double v) {
  char buf[32];
  std::snprintf(buf, sizeof buf, "%.6g", v);
  return buf;
}

Vec3 multiply(const Mat3& m, const Vec3& v) {
  Vec3 out{};
  for (std::size_t i = 0; i < 3; ++i)
    for (std::size_t j = 0; j < 3; ++j) out[i] += m[i][j] * v[j];
  return out;
}

}  // namespace

CageConfig cage_config_from_json(const common::JsonReader& j) {
  using common::Bound;
  j.object({"coil_matrix_nT_per_A", "ambient_nT", "current_limit_A", "ramp_A_per_s", "compliance_V",
            "current_readback_rel"});
  CageConfig c;
  if (j.has("coil_matrix_nT_per_A") != j.has("ambient_nT"))
    j.fail(
        "give both coil_matrix_nT_per_A and ambient_nT (the coil system's calibration), or "
        "neither");
  if (j.has("coil_matrix_nT_per_A")) {
    CageCalibration cal;
    cal.coil_matrix_nT_per_A = j.at("coil_matrix_nT_per_A").mat3();
    cal.ambient_nT = j.at("ambient_nT").vec3();
    try {
      inverse(cal.coil_matrix_nT_per_A);
    } catch (const std::invalid_argument& e) {
      j.at("coil_matrix_nT_per_A").fail(e.what());
    }
    c.calibration = cal;
  }
  if (const auto v = j.get("current_limit_A"))
    c.limits.current_limit_A = v->number(Bound::positive);
  if (const auto v = j.get("ramp_A_per_s")) c.limits.ramp_A_per_s = v->number(Bound::positive);
  if (const auto v = j.get("compliance_V")) c.limits.compliance_V = v->number(Bound::positive);
  if (const auto v = j.get("current_readback_rel")) {
    c.current_readback_rel = v->number(Bound::non_negative);
    if (c.current_readback_rel >= 0.1) v->fail("must be below 0.1 (10 %)");
  }
  return c;
}

Mat3 inverse(const Mat3& k) {
  Mat3 cof{};
  for (std::size_t i = 0; i < 3; ++i) {
    for (std::size_t j = 0; j < 3; ++j) {
      const std::size_t i1 = (i + 1) % 3, i2 = (i + 2) % 3, j1 = (j + 1) % 3, j2 = (j + 2) % 3;
      cof[i][j] = k[i1][j1] * k[i2][j2] - k[i1][j2] * k[i2][j1];
    }
  }
  const double det = k[0][0] * cof[0][0] + k[0][1] * cof[0][1] + k[0][2] * cof[0][2];
  double scale = 0.0;
  for (const auto& row : k)
    for (double x : row) scale = std::max(scale, std::abs(x));
  if (!(std::abs(det) > 1e-9 * scale * scale * scale))
    throw std::invalid_argument("the coil matrix is singular: no currents make a given field");
  Mat3 inv{};
  for (std::size_t i = 0; i < 3; ++i)
    for (std::size_t j = 0; j < 3; ++j) inv[i][j] = cof[j][i] / det;  // adjugate / det
  return inv;
}

Vec3 currents_for_field(const CageCalibration& c, const Vec3& field_nT) {
  Vec3 d{};
  for (std::size_t i = 0; i < 3; ++i) d[i] = field_nT[i] - c.ambient_nT[i];
  return multiply(inverse(c.coil_matrix_nT_per_A), d);
}

Vec3 field_for_currents(const CageCalibration& c, const Vec3& current_A) {
  Vec3 b = multiply(c.coil_matrix_nT_per_A, current_A);
  for (std::size_t i = 0; i < 3; ++i) b[i] += c.ambient_nT[i];
  return b;
}

double field_limit_nT(const CageCalibration& c, double current_limit_A) {
  const Mat3 inv = inverse(c.coil_matrix_nT_per_A);
  const Vec3 offset_A = multiply(inv, c.ambient_nT);
  double limit = INFINITY;
  for (std::size_t k = 0; k < 3; ++k) {
    const double gain = std::abs(inv[k][0]) + std::abs(inv[k][1]) + std::abs(inv[k][2]);
    limit = std::min(limit, (current_limit_A - std::abs(offset_A[k])) / gain);
  }
  return std::max(0.0, limit);
}

SupplyCage::SupplyCage(std::array<std::unique_ptr<instruments::CurrentSupply>, 3> supplies,
                       const CageCalibration& calibration, const CageLimits& limits,
                       instruments::Clock& clock)
    : supplies_(std::move(supplies)), calibration_(calibration), limits_(limits), clock_(clock) {
  inverse(calibration_.coil_matrix_nT_per_A);  // refuse a singular K before touching anything
  // Start from where the supplies are: an earlier host may have died with current flowing.
  for (std::size_t i = 0; i < 3; ++i) {
    commanded_A_[i] = supplies_[i]->current_setpoint_A();
    output_on_ = output_on_ || supplies_[i]->output();
  }
  safe_state();
}

SupplyCage::~SupplyCage() {
  try {
    safe_state();
  } catch (const InstrumentError&) {
    // A destructor cannot report; the next start takes the supplies to the safe state again.
  }
}

instruments::Identity SupplyCage::identify() {
  instruments::Identity out;
  out.model = "supply cage (";
  for (std::size_t i = 0; i < 3; ++i) {
    const auto id = supplies_[i]->identify();
    out.model += (i ? ", " : "") + id.model;
    out.serial += (i ? "/" : "") + id.serial;
    out.firmware += (i ? "/" : "") + id.firmware;
  }
  out.model += ")";
  return out;
}

double SupplyCage::field_limit_nT() {
  return cage::field_limit_nT(calibration_, limits_.current_limit_A);
}

void SupplyCage::set_field(const instruments::Vec3& setpoint_nT) {
  const double limit = field_limit_nT();
  for (std::size_t i = 0; i < 3; ++i) {
    if (!std::isfinite(setpoint_nT[i]) || std::abs(setpoint_nT[i]) > limit)
      throw InstrumentError(kName, "set_field",
                            std::string("setpoint ") + kAxis[i] + " = " +
                                number_text(setpoint_nT[i]) + " nT is beyond the field limit " +
                                number_text(limit) + " nT; nothing written");
  }
  set_currents_A(currents_for_field(calibration_, setpoint_nT));
}

void SupplyCage::set_currents_A(const Vec3& target) {
  for (std::size_t i = 0; i < 3; ++i) {
    if (!std::isfinite(target[i]) || std::abs(target[i]) > limits_.current_limit_A)
      throw InstrumentError(kName, "set_currents",
                            std::string("supply ") + kAxis[i] + " would need " +
                                number_text(target[i]) + " A, beyond the limit " +
                                number_text(limits_.current_limit_A) + " A; nothing written");
  }
  target_A_ = target;
  if (output_on_) slew_to(target_A_);
}

void SupplyCage::slew_to(const Vec3& target_A) {
  const double max_step = limits_.ramp_A_per_s * limits_.step_s;
  for (;;) {
    bool arrived = true;
    for (std::size_t i = 0; i < 3; ++i) {
      const double delta = std::clamp(target_A[i] - commanded_A_[i], -max_step, max_step);
      if (delta == 0.0) continue;
      const double next = commanded_A_[i] + delta;
      supplies_[i]->set_current_A(next);
      commanded_A_[i] = next;
      if (next != target_A[i]) arrived = false;
    }
    if (arrived) return;
    clock_.sleep_for(limits_.step_s);
  }
}

instruments::Vec3 SupplyCage::read_field() {
  return field_for_currents(calibration_, read_current_A());
}

instruments::Vec3 SupplyCage::read_current_A() {
  return {supplies_[0]->measure_current_A(), supplies_[1]->measure_current_A(),
          supplies_[2]->measure_current_A()};
}

void SupplyCage::set_output(bool enabled) {
  if (!enabled) {
    safe_state();
    return;
  }
  // Switched on at 0 A and slewed from there: an output switched on at a current would step it.
  slew_to({0.0, 0.0, 0.0});
  for (auto& s : supplies_) {
    s->set_compliance_V(limits_.compliance_V);
    s->set_output(true);
  }
  output_on_ = true;
  slew_to(target_A_);
}

instruments::CoilStatus SupplyCage::status() {
  instruments::CoilStatus st;
  st.output_on = true;
  st.settled = true;
  for (std::size_t i = 0; i < 3; ++i) {
    st.output_on = supplies_[i]->output() && st.output_on;
    const double measured = supplies_[i]->measure_current_A();
    if (std::abs(measured - commanded_A_[i]) > limits_.settle_tolerance_A) st.settled = false;
  }
  st.ramping = false;
  st.remote = true;
  st.interlock_ok = true;
  st.server_heartbeat = ++heartbeat_;
  return st;
}

void SupplyCage::reset_faults() {}

void SupplyCage::arm_watchdog(std::chrono::milliseconds) {}

void SupplyCage::disarm_watchdog() {}

void SupplyCage::safe_state() {
  std::optional<InstrumentError> first;
  try {
    slew_to({0.0, 0.0, 0.0});
  } catch (const InstrumentError& e) {
    first = e;
  }
  // Each supply is set to 0 A and switched off even when another one did not answer: the
  // ones that do answer must not keep their current.
  for (std::size_t i = 0; i < 3; ++i) {
    try {
      supplies_[i]->set_current_A(0.0);
      commanded_A_[i] = 0.0;
      supplies_[i]->set_output(false);
    } catch (const InstrumentError& e) {
      if (!first) first = e;
    }
  }
  output_on_ = false;
  if (first) throw *first;
}

}  // namespace hb::cage
