#include "hb/sim/sensor_model.hpp"

#include <algorithm>
#include <cmath>
#include <stdexcept>

namespace hb::sim {

SensorModel::SensorModel(const SensorTruth& truth, std::function<Vec3(double t_s)> field_at,
                         std::uint64_t seed)
    : truth_(truth), field_at_(std::move(field_at)), rng_(seed) {
  for (double& d : delta_session_nT_) d = truth_.session_sigma_nT * unit_normal_(rng_);
}

void SensorModel::set_power(bool on, double /*t_s*/) {
  std::lock_guard lock(mutex_);
  if (on == powered_) return;
  powered_ = on;
  if (!on) return;
  ++power_ups_;
  settings_ = SensorSettings{};
  for (double& d : delta_session_nT_) d = truth_.session_sigma_nT * unit_normal_(rng_);
  invalid_left_ = kInvalidAfterPulse;
}

bool SensorModel::powered() const {
  std::lock_guard lock(mutex_);
  return powered_;
}

std::uint64_t SensorModel::power_ups() const {
  std::lock_guard lock(mutex_);
  return power_ups_;
}

SensorSettings SensorModel::settings() const {
  std::lock_guard lock(mutex_);
  return settings_;
}

void SensorModel::apply(const SensorSettings& s) {
  if (!is_supported_rate(s.rate_sps)) {
    throw std::invalid_argument("rate " + std::to_string(s.rate_sps) +
                                " sps is not one the HMR2300 offers");
  }
  if (s.device_id < 0 || s.device_id > 98) {
    throw std::invalid_argument("device id " + std::to_string(s.device_id) + " is outside 00-98");
  }
  if (!instruments::kHmr2300.offers_baud(s.baud)) {
    throw std::invalid_argument("baud " + std::to_string(s.baud) + " is not " +
                                instruments::kHmr2300.bauds_text());
  }
  std::lock_guard lock(mutex_);
  settings_ = s;
}

void SensorModel::set_reset_pulse() {
  std::lock_guard lock(mutex_);
  invalid_left_ = kInvalidAfterPulse;
}

SensorReading SensorModel::sample(double t_s) {
  if (!powered()) throw std::logic_error("SensorModel::sample: the sensor is powered off");
  // The field first, outside this lock: the coil takes its own lock, and the coil's DUT relay
  // hook takes this one, so nesting them here could deadlock.
  const Vec3 B = field_at_(t_s);
  const TempcoTruth& tc = truth_.tempco;
  const double dT_C = temperature_C_at_ ? temperature_C_at_(t_s) - tc.T_ref_C : 0.0;
  std::lock_guard lock(mutex_);
  if (!powered_) throw std::logic_error("SensorModel::sample: the sensor is powered off");
  if (stuck_ && last_) {
    SensorReading r = *last_;
    r.t_s = t_s;
    r.valid = true;
    return r;
  }
  SensorReading r;
  r.t_s = t_s;
  r.valid = invalid_left_ == 0;
  if (invalid_left_ > 0) --invalid_left_;
  constexpr double kMaxNt = kMaxCounts * kNanoteslaPerCount;
  for (std::size_t i = 0; i < 3; ++i) {
    // W = B0 + δ_session + Σ_j b_ij·[B_j ≠ 0] + A·B + noise (paper eq. 6, docs/simulation.md).
    // With temperature: B0_i + o_i·ΔT, and row i of A times 1 + s_i·ΔT (physics.hpp).
    double w = truth_.B0_nT[i] + tc.offset_nT_per_C[i] * dT_C + delta_session_nT_[i];
    const double gain = 1.0 + tc.scale_ppm_per_C[i] * 1e-6 * dT_C;
    for (std::size_t j = 0; j < 3; ++j) {
      if (std::abs(B[j]) > truth_.b_threshold_nT) w += truth_.b_ij_nT[i][j];
      w += gain * truth_.A[i][j] * B[j];
    }
    w += truth_.noise_nT * unit_normal_(rng_);
    const double counts =
        std::clamp(std::round(w / kNanoteslaPerCount), static_cast<double>(-kMaxCounts),
                   static_cast<double>(kMaxCounts));
    r.counts[i] = static_cast<std::int32_t>(counts);
    r.field_nT[i] = truth_.quantize ? counts * kNanoteslaPerCount : std::clamp(w, -kMaxNt, kMaxNt);
  }
  last_ = r;
  return r;
}

void SensorModel::set_temperature_source(std::function<double(double t_s)> temperature_C_at) {
  std::lock_guard lock(mutex_);
  temperature_C_at_ = std::move(temperature_C_at);
}

Vec3 SensorModel::session_offset_nT() const {
  std::lock_guard lock(mutex_);
  return delta_session_nT_;
}

void SensorModel::set_silent(bool silent) {
  std::lock_guard lock(mutex_);
  silent_ = silent;
}

bool SensorModel::silent() const {
  std::lock_guard lock(mutex_);
  return silent_;
}

void SensorModel::set_stuck(bool stuck) {
  std::lock_guard lock(mutex_);
  stuck_ = stuck;
}

bool SensorModel::stuck() const {
  std::lock_guard lock(mutex_);
  return stuck_;
}

SimWorld::SimWorld(const SimConfig& config, instruments::Clock& clock_in)
    : clock(clock_in),
      coil(config.coil, clock_in, config.seed),
      chamber(config.chamber, clock_in, config.seed ^ kChamberSeedSalt),
      sensor(
          config.sensor,
          [this](double t_s) {
            return field_source ? field_source(t_s) : coil.field_at_dut_nT(t_s);
          },
          config.seed ^ kSensorSeedSalt),
      faults(std::make_shared<FaultSchedule>(config.faults)) {
  coil.on_dut_power([this](bool on, double t_s) { sensor.set_power(on, t_s); });
  sensor.set_temperature_source([this](double t_s) { return chamber.dut_C(t_s); });
}

void SimWorld::apply_due_faults() {
  if (faults->size() == 0) return;
  const double now = clock.now_s();
  for (const FaultEvent& e : faults->take_due(kCoilDeviceFaults, now)) apply_coil_fault(coil, e);
  for (const FaultEvent& e : faults->take_due(kSensorDeviceFaults, now)) {
    apply_sensor_fault(sensor, e);
  }
}

bool apply_coil_fault(CoilSystem& coil, const FaultEvent& event) {
  switch (event.fault.kind) {
    case FaultKind::latch_fault:
      if (event.starts) coil.latch_fault(event.fault.bits);
      return true;
    case FaultKind::interlock_open:
      if (event.starts) coil.set_interlock_closed(false);
      return true;
    case FaultKind::stop_server_heartbeat:
      if (event.starts) coil.set_server_heartbeat_running(false);
      return true;
    case FaultKind::sensor_unplug:
      if (event.starts) coil.set_dut_power(false);
      return true;
    default:
      return false;
  }
}

bool apply_sensor_fault(SensorModel& sensor, const FaultEvent& event) {
  switch (event.fault.kind) {
    case FaultKind::sensor_silent:
      sensor.set_silent(event.starts);
      return true;
    case FaultKind::sensor_stuck:
      sensor.set_stuck(event.starts);
      return true;
    default:
      return false;
  }
}

}  // namespace hb::sim
