#pragma once
// The simulated supply cage as devices (docs/cage.md): three bipolar current supplies, each
// driving one coil, and the reference magnetometer at the centre, without the SCPI text. The
// SCPI servers of `bench sim` map commands onto them; the in-process SimSupply and
// SimReferenceMagnetometer call them directly. Thread-safe.
//
// A supply regulates its current to the setpoint while its output is on (to 0 A while it is
// off); the coil's inductance makes the current follow with the first-order lag τ = L/R, exact
// because it is integrated analytically. The voltage at the terminals is then R·I + L·dI/dt =
// R·I_target, shown up to the compliance.
#include <array>
#include <memory>
#include <mutex>
#include <random>
#include <string>

#include "hb/instruments/clock.hpp"
#include "hb/instruments/current_supply.hpp"
#include "hb/instruments/reference_magnetometer.hpp"
#include "hb/sim/coil_system.hpp"
#include "hb/sim/physics.hpp"

namespace hb::sim {

struct SupplyIdentity {
  std::string maker = "HB-Sim";
  std::string model = "BPS-3A";
  std::string serial;
  std::string firmware = "1.0";
};

class BipolarSupplyModel {
 public:
  static constexpr double kDefaultCompliance_V = 20.0;
  BipolarSupplyModel(SupplyIdentity identity, const CageTruth& truth, instruments::Clock& clock,
                     std::uint64_t seed);

  const SupplyIdentity& identity() const { return identity_; }
  // |current| beyond the supply's range: DeviceRefusal(illegal_value), nothing changes.
  void set_current_setpoint_A(double current_A);
  double current_setpoint_A() const;
  void set_compliance_V(double voltage_V);  // > 0, else DeviceRefusal(illegal_value)
  double compliance_V() const;
  void set_output(bool on);
  bool output() const;
  void reset();  // *RST: output off, 0 A, default compliance

  double current_A(double t_s);  // the true current at t (no noise)
  double measured_current_A();   // at clock.now_s(), with the read noise
  double measured_voltage_V();   // at clock.now_s()

 private:
  void advance_locked(double t_s);
  double target_locked() const;

  SupplyIdentity identity_;
  CageTruth truth_;
  instruments::Clock& clock_;
  mutable std::mutex mutex_;
  std::mt19937_64 rng_;
  double setpoint_A_ = 0.0;
  double compliance_V_ = kDefaultCompliance_V;
  bool output_ = false;
  double current_A_ = 0.0;
  double t_s_ = 0.0;
};

// The three supplies, the field they make and the reference magnetometer that reads it.
class SimCage {
 public:
  static constexpr std::uint64_t kSeedSalt = 0xC2B2AE3D27D4EB4Full;
  SimCage(const SimConfig& config, instruments::Clock& clock);
  SimCage(const SimCage&) = delete;
  SimCage& operator=(const SimCage&) = delete;

  instruments::Clock& clock() { return clock_; }
  BipolarSupplyModel& supply(std::size_t axis) { return *supplies_.at(axis); }
  const CageTruth& truth() const { return truth_; }
  // K·I(t) + B_ambient, I the supplies' true currents.
  Vec3 field_nT(double t_s);
  // The reference magnetometer's reading now: the field plus its noise.
  Vec3 reference_reading_nT();
  const ReferenceTruth& reference() const { return reference_; }

 private:
  instruments::Clock& clock_;
  CageTruth truth_;
  ReferenceTruth reference_;
  std::array<std::unique_ptr<BipolarSupplyModel>, 3> supplies_;
  std::mutex mutex_;  // guards rng_
  std::mt19937_64 rng_;
};

// In-process views of a SimCage for the instrument interfaces.
class SimSupply final : public instruments::CurrentSupply {
 public:
  explicit SimSupply(BipolarSupplyModel& model);
  instruments::Identity identify() override;
  void set_current_A(double current_A) override;
  double current_setpoint_A() override;
  double measure_current_A() override;
  void set_compliance_V(double voltage_V) override;
  double measure_voltage_V() override;
  void set_output(bool on) override;
  bool output() override;
  void reset() override;

 private:
  BipolarSupplyModel& model_;
};

class SimReferenceMagnetometer final : public instruments::ReferenceMagnetometer {
 public:
  explicit SimReferenceMagnetometer(SimCage& cage);
  instruments::Identity identify() override;
  Vec3 read_field_nT() override;

 private:
  SimCage& cage_;
};

inline constexpr const char* kSimReferenceMaker = "HB-Sim";
inline constexpr const char* kSimReferenceModel = "TFM-3";

}  // namespace hb::sim
