#include "hb/sim/chamber_model.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>

namespace hb::sim {

namespace {

// Integration step: well below every lag the chamber is given, and short enough that a
// ramp's corner is resolved.
constexpr double kMaxStep_s = 1.0;
constexpr double kHeartbeatPeriod_s = 0.1;  // docs/protocols/chamber-modbus.md, IR 8

std::string number_text(double v) {
  char buf[32];
  std::snprintf(buf, sizeof buf, "%.6g", v);
  return buf;
}

}  // namespace

ChamberModel::ChamberModel(const ChamberParams& params, instruments::Clock& clock,
                           std::uint64_t seed)
    : params_(params),
      clock_(clock),
      rng_(seed),
      setpoint_C_(params.ambient_C),
      ramp_C_per_min_(params.ramp_C_per_min),
      band_C_(params.deviation_band_C) {
  state_.t_s = clock_.now_s();
  state_.working_C = state_.air_C = state_.dut_C = params_.ambient_C;
}

void ChamberModel::advance_locked(double t_s) {
  while (state_.t_s < t_s) {
    const double dt = std::min(kMaxStep_s, t_s - state_.t_s);
    if (running_) {
      const double step = ramp_C_per_min_ > 0.0 ? ramp_C_per_min_ / 60.0 * dt : INFINITY;
      const double gap = setpoint_C_ - state_.working_C;
      state_.working_C += std::clamp(gap, -step, step);
    } else {
      state_.working_C = params_.ambient_C;
    }
    // Exact first-order responses over the step to inputs held through it.
    state_.air_C += (state_.working_C - state_.air_C) * (1.0 - std::exp(-dt / params_.tau_s));
    state_.dut_C += (state_.air_C - state_.dut_C) * (1.0 - std::exp(-dt / params_.dut_tau_s));
    state_.t_s += dt;
  }
}

void ChamberModel::set_setpoint_C(double setpoint_C) {
  if (!std::isfinite(setpoint_C) || setpoint_C < params_.min_C || setpoint_C > params_.max_C)
    throw DeviceRefusal(DeviceRefusal::Kind::illegal_value,
                        "setpoint " + number_text(setpoint_C) + " °C outside " +
                            number_text(params_.min_C) + ".." + number_text(params_.max_C));
  std::lock_guard lock(mutex_);
  advance_locked(clock_.now_s());
  setpoint_C_ = setpoint_C;
}

double ChamberModel::setpoint_C() const {
  std::lock_guard lock(mutex_);
  return setpoint_C_;
}

void ChamberModel::set_ramp_rate_C_per_min(double rate_C_per_min) {
  if (!std::isfinite(rate_C_per_min) || rate_C_per_min < 0.0)
    throw DeviceRefusal(DeviceRefusal::Kind::illegal_value, "ramp rate below 0");
  std::lock_guard lock(mutex_);
  advance_locked(clock_.now_s());
  ramp_C_per_min_ = rate_C_per_min;
}

double ChamberModel::ramp_rate_C_per_min() const {
  std::lock_guard lock(mutex_);
  return ramp_C_per_min_;
}

void ChamberModel::set_deviation_band_C(double band_C) {
  if (!std::isfinite(band_C) || band_C <= 0.0)
    throw DeviceRefusal(DeviceRefusal::Kind::illegal_value, "deviation band must be > 0");
  std::lock_guard lock(mutex_);
  band_C_ = band_C;
}

double ChamberModel::deviation_band_C() const {
  std::lock_guard lock(mutex_);
  return band_C_;
}

void ChamberModel::set_running(bool running) {
  std::lock_guard lock(mutex_);
  advance_locked(clock_.now_s());
  if (running && alarms_ != 0)
    throw DeviceRefusal(DeviceRefusal::Kind::device_failure,
                        "alarm latched: " + instruments::describe_chamber_alarms(alarms_));
  if (running && !running_) state_.working_C = state_.air_C;
  running_ = running;
}

void ChamberModel::reset_alarms() {
  std::lock_guard lock(mutex_);
  alarms_ = 0;
}

void ChamberModel::latch_alarm(std::uint16_t bits) {
  std::lock_guard lock(mutex_);
  advance_locked(clock_.now_s());
  alarms_ = static_cast<std::uint16_t>(alarms_ | bits);
  if (alarms_ != 0) running_ = false;
}

instruments::ChamberReading ChamberModel::reading() {
  std::lock_guard lock(mutex_);
  advance_locked(clock_.now_s());
  const double n = params_.noise_C;
  return {state_.air_C + n * unit_normal_(rng_), state_.working_C,
          state_.dut_C + n * unit_normal_(rng_)};
}

instruments::ChamberStatus ChamberModel::status() {
  std::lock_guard lock(mutex_);
  const double now = clock_.now_s();
  advance_locked(now);
  instruments::ChamberStatus s;
  s.running = running_;
  s.ramping = running_ && state_.working_C != setpoint_C_;
  s.at_setpoint = running_ && std::abs(state_.air_C - setpoint_C_) <= band_C_;
  s.alarms = alarms_;
  s.any_alarm = alarms_ != 0;
  s.server_heartbeat = static_cast<std::uint16_t>(
      static_cast<std::uint64_t>(std::max(0.0, now) / kHeartbeatPeriod_s) & 0xFFFFu);
  return s;
}

double ChamberModel::dut_C(double t_s) {
  std::lock_guard lock(mutex_);
  advance_locked(t_s);
  return state_.dut_C;
}

double ChamberModel::air_C(double t_s) {
  std::lock_guard lock(mutex_);
  advance_locked(t_s);
  return state_.air_C;
}

SimChamber::SimChamber(ChamberModel& model, instruments::TemperatureRange limits)
    : model_(model), limits_(limits) {}

instruments::Identity SimChamber::identify() {
  return {model_.params().model, model_.params().serial, "protocol 1.0"};
}

instruments::TemperatureRange SimChamber::setpoint_range_C() {
  return {std::max(model_.params().min_C, limits_.min_C),
          std::min(model_.params().max_C, limits_.max_C)};
}

void SimChamber::set_setpoint_C(double setpoint_C) {
  const auto range = setpoint_range_C();
  if (!std::isfinite(setpoint_C) || !range.contains(setpoint_C))
    throw instruments::InstrumentError("chamber sim", "set_setpoint_C",
                                       "setpoint " + number_text(setpoint_C) + " °C is outside " +
                                           number_text(range.min_C) + ".." +
                                           number_text(range.max_C) +
                                           " °C (the chamber's range within the DUT's); nothing "
                                           "written",
                                       false);
  model_.set_setpoint_C(setpoint_C);
}

double SimChamber::setpoint_C() { return model_.setpoint_C(); }

void SimChamber::set_ramp_rate_C_per_min(double rate_C_per_min) {
  try {
    model_.set_ramp_rate_C_per_min(rate_C_per_min);
  } catch (const DeviceRefusal& e) {
    throw instruments::InstrumentError("chamber sim", "set_ramp_rate_C_per_min", e.what(), false);
  }
}

instruments::ChamberReading SimChamber::read_temperature() { return model_.reading(); }

void SimChamber::set_running(bool running) {
  try {
    model_.set_running(running);
  } catch (const DeviceRefusal& e) {
    throw instruments::InstrumentError("chamber sim", "set_running",
                                       std::string("run refused: ") + e.what(), false);
  }
}

instruments::ChamberStatus SimChamber::status() { return model_.status(); }
void SimChamber::reset_alarms() { model_.reset_alarms(); }

}  // namespace hb::sim
