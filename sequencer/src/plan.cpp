#include "hb/sequencer/plan.hpp"

#include <algorithm>
#include <array>
#include <cmath>
#include <utility>

namespace hb::sequencer {

namespace {

constexpr std::array<std::pair<StepKind, const char*>, 4> kKindNames{{
    {StepKind::dwell, "dwell"},
    {StepKind::power_cycle, "power_cycle"},
    {StepKind::prompt, "prompt"},
    {StepKind::wait, "wait"},
}};

constexpr std::array<std::pair<StepRole, calib::Role>, 4> kDwellRoles{{
    {StepRole::zero_field, calib::Role::zero_field},
    {StepRole::fit, calib::Role::fit},
    {StepRole::check, calib::Role::check},
    {StepRole::validation, calib::Role::validation},
}};

template <typename E, std::size_t N>
const char* name_of(const std::array<std::pair<E, const char*>, N>& names, E value) {
  for (const auto& [e, name] : names) {
    if (e == value) return name;
  }
  return "unknown";
}

template <typename E, std::size_t N>
std::optional<E> value_of(const std::array<std::pair<E, const char*>, N>& names,
                          const std::string& s) {
  for (const auto& [e, name] : names) {
    if (s == name) return e;
  }
  return std::nullopt;
}

}  // namespace

const char* to_string(StepKind k) { return name_of(kKindNames, k); }
std::optional<calib::Role> calib_role(StepRole r) {
  for (const auto& [step, role] : kDwellRoles)
    if (step == r) return role;
  return std::nullopt;
}

const char* to_string(StepRole r) {
  const auto role = calib_role(r);
  return role ? calib::to_string(*role) : "none";
}

std::optional<StepKind> step_kind_from_string(const std::string& s) {
  return value_of(kKindNames, s);
}
std::optional<StepRole> step_role_from_string(const std::string& s) {
  if (s == "none") return StepRole::none;
  const auto role = calib::role_from_string(s);
  if (!role) return std::nullopt;
  for (const auto& [step, r] : kDwellRoles)
    if (r == *role) return step;
  return std::nullopt;
}

std::size_t Plan::total_samples() const {
  std::size_t n = 0;
  for (const auto& s : steps) {
    if (s.kind == StepKind::dwell) n += s.samples;
  }
  return n;
}

namespace {

double worst_axis_change(const Vec3& from, const Vec3& to) {
  double worst = 0.0;
  for (std::size_t i = 0; i < 3; ++i) worst = std::max(worst, std::abs(to[i] - from[i]));
  return worst;
}

// When a first-order lag of time constant tau, started `change` away from its target, is
// within `tolerance` of it: change·e^(−t/τ) = tolerance.
double lag_time_s(double change, double tolerance, double tau_s) {
  if (!(change > tolerance) || !(tolerance > 0.0)) return 0.0;
  return tau_s * std::log(change / tolerance);
}

// The run waits `minimum` and then re-reads every kReadbackPoll_s until the lag is over
// (bounded by `extra_max`): the time it leaves the loop is on that grid.
double polled_wait_s(double needed, double minimum, double extra_max) {
  // Less than a millisecond more is over by the time the readback has been read.
  if (needed <= minimum + 1e-3) return minimum;
  const double polls = std::ceil((needed - minimum) / kReadbackPoll_s - 1e-9);
  return minimum + std::min(polls * kReadbackPoll_s, extra_max);
}

}  // namespace

double chamber_return_s(double from_C, double to_C, double ramp_C_per_min, double chamber_tau_s) {
  const double ramp_s =
      ramp_C_per_min > 0.0 ? std::abs(to_C - from_C) / ramp_C_per_min * 60.0 : 0.0;
  const double lag_C =
      ramp_C_per_min > 0.0 ? ramp_C_per_min / 60.0 * chamber_tau_s : std::abs(to_C - from_C);
  const double settle_s =
      lag_C > kChamberSafeBand_C ? chamber_tau_s * std::log(lag_C / kChamberSafeBand_C) : 0.0;
  return std::min(kChamberSafeMax_s, ramp_s + settle_s);
}

double soak_time_s(const Soak& soak, double chamber_tau_s) {
  const double span_C = std::abs(soak.setpoint_C - soak.from_C);
  const double ramp_s = soak.ramp_C_per_min > 0.0 ? span_C / soak.ramp_C_per_min * 60.0 : 0.0;
  // Behind a ramp a first-order lag trails by rate × tau; after a step, by the step.
  const double lag_C = soak.ramp_C_per_min > 0.0
                           ? std::min(span_C, soak.ramp_C_per_min / 60.0 * chamber_tau_s)
                           : span_C;
  const double settle_s =
      lag_C > soak.within_C ? chamber_tau_s * std::log(lag_C / soak.within_C) : 0.0;
  return ramp_s + settle_s + soak.stable_s + soak.dut_lag_s;
}

double LabTimeEstimate::total_s() const {
  double t = start_s + end_s;
  for (const double s : steps_s) t += s;
  return t;
}

LabTimeEstimate estimate_lab_time(const Plan& plan, const InstrumentTiming& timing) {
  LabTimeEstimate e;
  e.start_s = timing.sensor_configure_s;
  e.steps_s.reserve(plan.steps.size());
  e.settle_s.reserve(plan.steps.size());
  Vec3 field{0.0, 0.0, 0.0};  // a run starts at zero field, and every dwell leaves its own
  bool powered_up = false;    // the next dwell is the first after a power-up
  std::optional<double> last_plateau_C;
  double ramp_C_per_min = 0.0;
  for (const auto& s : plan.steps) {
    double settle = 0.0;
    double t = 0.0;
    switch (s.kind) {
      case StepKind::dwell: {
        const double lag = lag_time_s(worst_axis_change(field, s.field_nT), s.field_tolerance_nT,
                                      timing.coil_tau_s);
        settle = polled_wait_s(lag, s.settle_s, kMaxExtraSettle_s);
        double readings = static_cast<double>(s.samples);
        if (powered_up) readings += static_cast<double>(timing.invalid_after_power_up);
        t = settle + readings / plan.sensor.rate_hz;
        field = s.field_nT;
        powered_up = false;
        break;
      }
      case StepKind::power_cycle:
        t = timing.sensor_stop_s + s.off_s + s.on_s + timing.sensor_configure_s;
        powered_up = true;
        break;
      case StepKind::wait:
        t = s.soak ? soak_time_s(*s.soak, timing.chamber_tau_s) : s.wait_s;
        if (s.soak) last_plateau_C = s.soak->setpoint_C, ramp_C_per_min = s.soak->ramp_C_per_min;
        break;
      case StepKind::prompt:
        // An operator's answer time is unknown; the estimate counts the bench only.
        break;
    }
    e.steps_s.push_back(t);
    e.settle_s.push_back(settle);
  }
  const double ramp = lag_time_s(worst_axis_change(field, {0.0, 0.0, 0.0}), kSafeFieldTolerance_nT,
                                 timing.coil_tau_s);
  e.end_s = polled_wait_s(ramp, 0.0, kSafeRampMax_s) + timing.sensor_stop_s;
  // A thermal run ends with the chamber brought back to the room.
  if (last_plateau_C)
    e.end_s +=
        chamber_return_s(*last_plateau_C, timing.room_C, ramp_C_per_min, timing.chamber_tau_s);
  return e;
}

double Plan::estimated_lab_time_s(const InstrumentTiming& timing) const {
  return estimate_lab_time(*this, timing).total_s();
}

std::vector<calib::Model> Analysis::models() const {
  std::vector<calib::Model> out{model};
  for (const auto m : compare)
    if (m != model) out.push_back(m);
  return out;
}

}  // namespace hb::sequencer
