#include "hb/sim/supply_cage.hpp"

#include <algorithm>
#include <cmath>
#include <numbers>

namespace hb::sim {

namespace {

constexpr const char* kAxisSerial[] = {"SIM-PSU-X", "SIM-PSU-Y", "SIM-PSU-Z"};

std::string amps(double a) { return std::to_string(a) + " A"; }

}  // namespace

// --- BipolarSupplyModel ---

BipolarSupplyModel::BipolarSupplyModel(SupplyIdentity identity, const CageTruth& truth,
                                       instruments::Clock& clock, std::uint64_t seed)
    : identity_(std::move(identity)), truth_(truth), clock_(clock), rng_(seed) {
  t_s_ = clock_.now_s();
}

double BipolarSupplyModel::target_locked() const { return output_ ? setpoint_A_ : 0.0; }

void BipolarSupplyModel::advance_locked(double t_s) {
  if (t_s <= t_s_) return;
  // The exact solution of L dI/dt = R (I_target − I) over the interval.
  const double decay = std::exp(-(t_s - t_s_) / truth_.tau_s);
  const double target = target_locked();
  current_A_ = target + (current_A_ - target) * decay;
  t_s_ = t_s;
}

void BipolarSupplyModel::set_current_setpoint_A(double current_A) {
  if (!std::isfinite(current_A) || std::abs(current_A) > truth_.supply_max_current_A)
    throw DeviceRefusal(
        DeviceRefusal::Kind::illegal_value,
        "current " + amps(current_A) + " outside ±" + amps(truth_.supply_max_current_A));
  std::lock_guard lock(mutex_);
  advance_locked(clock_.now_s());
  setpoint_A_ = current_A;
}

double BipolarSupplyModel::current_setpoint_A() const {
  std::lock_guard lock(mutex_);
  return setpoint_A_;
}

void BipolarSupplyModel::set_compliance_V(double voltage_V) {
  if (!(voltage_V > 0.0) || !std::isfinite(voltage_V))
    throw DeviceRefusal(DeviceRefusal::Kind::illegal_value, "compliance must be > 0 V");
  std::lock_guard lock(mutex_);
  compliance_V_ = voltage_V;
}

double BipolarSupplyModel::compliance_V() const {
  std::lock_guard lock(mutex_);
  return compliance_V_;
}

void BipolarSupplyModel::set_output(bool on) {
  std::lock_guard lock(mutex_);
  advance_locked(clock_.now_s());
  output_ = on;
}

bool BipolarSupplyModel::output() const {
  std::lock_guard lock(mutex_);
  return output_;
}

void BipolarSupplyModel::reset() {
  std::lock_guard lock(mutex_);
  advance_locked(clock_.now_s());
  output_ = false;
  setpoint_A_ = 0.0;
  compliance_V_ = kDefaultCompliance_V;
}

double BipolarSupplyModel::current_A(double t_s) {
  std::lock_guard lock(mutex_);
  advance_locked(t_s);
  return current_A_;
}

double BipolarSupplyModel::measured_current_A() {
  std::lock_guard lock(mutex_);
  advance_locked(clock_.now_s());
  std::normal_distribution<double> noise(0.0, truth_.current_noise_A);
  return current_A_ + (truth_.current_noise_A > 0.0 ? noise(rng_) : 0.0);
}

double BipolarSupplyModel::measured_voltage_V() {
  std::lock_guard lock(mutex_);
  advance_locked(clock_.now_s());
  const double v = truth_.resistance_ohm * target_locked();
  return std::clamp(v, -compliance_V_, compliance_V_);
}

// --- SimCage ---

SimCage::SimCage(const SimConfig& config, instruments::Clock& clock)
    : clock_(clock),
      truth_(config.cage),
      reference_(config.reference),
      rng_(config.seed ^ kSeedSalt) {
  for (std::size_t i = 0; i < 3; ++i) {
    SupplyIdentity id;
    id.serial = kAxisSerial[i];
    supplies_[i] =
        std::make_unique<BipolarSupplyModel>(id, truth_, clock_, (config.seed ^ kSeedSalt) + 1 + i);
  }
}

Vec3 SimCage::field_nT(double t_s) {
  Vec3 current{};
  for (std::size_t j = 0; j < 3; ++j) current[j] = supplies_[j]->current_A(t_s);
  Vec3 b = truth_.ambient_nT;
  for (std::size_t i = 0; i < 3; ++i)
    for (std::size_t j = 0; j < 3; ++j) b[i] += truth_.coil_matrix_nT_per_A[i][j] * current[j];
  const double swing = std::sin(2.0 * std::numbers::pi * t_s / truth_.drift_period_s);
  for (std::size_t i = 0; i < 3; ++i) b[i] += 0.5 * truth_.drift_swing_nT[i] * swing;
  if (truth_.drift_noise_nT > 0.0) {
    std::lock_guard lock(mutex_);
    std::normal_distribution<double> noise(0.0, truth_.drift_noise_nT);
    for (double& x : b) x += noise(rng_);
  }
  return b;
}

Vec3 SimCage::reference_reading_nT() {
  Vec3 b = field_nT(clock_.now_s());
  for (std::size_t i = 0; i < 3; ++i)
    b[i] = (1.0 + reference_.scale_error_rel[i]) * b[i] + reference_.offset_nT[i];
  std::lock_guard lock(mutex_);
  std::normal_distribution<double> noise(0.0, reference_.noise_nT);
  if (reference_.noise_nT > 0.0)
    for (double& x : b) x += noise(rng_);
  return b;
}

// --- in-process views ---

namespace {

instruments::InstrumentError refused(const BipolarSupplyModel& m, const char* operation,
                                     const DeviceRefusal& e) {
  return instruments::InstrumentError("supply " + m.identity().serial + " (sim)", operation,
                                      e.what());
}

}  // namespace

SimSupply::SimSupply(BipolarSupplyModel& model) : model_(model) {}

instruments::Identity SimSupply::identify() {
  const auto& id = model_.identity();
  return {id.maker + " " + id.model, id.serial, id.firmware};
}

void SimSupply::set_current_A(double current_A) {
  try {
    model_.set_current_setpoint_A(current_A);
  } catch (const DeviceRefusal& e) {
    throw refused(model_, "set_current", e);
  }
}

double SimSupply::current_setpoint_A() { return model_.current_setpoint_A(); }
double SimSupply::measure_current_A() { return model_.measured_current_A(); }

void SimSupply::set_compliance_V(double voltage_V) {
  try {
    model_.set_compliance_V(voltage_V);
  } catch (const DeviceRefusal& e) {
    throw refused(model_, "set_compliance", e);
  }
}

double SimSupply::measure_voltage_V() { return model_.measured_voltage_V(); }
void SimSupply::set_output(bool on) { model_.set_output(on); }
bool SimSupply::output() { return model_.output(); }
void SimSupply::reset() { model_.reset(); }

SimReferenceMagnetometer::SimReferenceMagnetometer(SimCage& cage) : cage_(cage) {}

instruments::Identity SimReferenceMagnetometer::identify() {
  return {std::string(kSimReferenceMaker) + " " + kSimReferenceModel, cage_.reference().serial,
          "1.0"};
}

Vec3 SimReferenceMagnetometer::read_field_nT() { return cage_.reference_reading_nT(); }

}  // namespace hb::sim
