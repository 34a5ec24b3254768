#pragma once
// A coil system made of three bipolar current supplies, one per axis (docs/cage.md), as the
// CoilController the sequencer drives. The field is the coil system's calibration applied to
// the currents: B = K·I + B_ambient, K in nT per A with the cross-coupling of the axes, so a
// setpoint becomes I = K⁻¹(B − B_ambient) and the readback is K·I_measured + B_ambient.
//
// A supply has no watchdog: a host that dies leaves its current flowing. So this controller
// takes the supplies to the safe state (every current ramped to 0 A, every output off) when it
// is made, whatever an earlier host left, and again when the output is switched off and when it
// is destroyed.
#include <array>
#include <cstdint>
#include <memory>
#include <optional>
#include <string>

#include "hb/common/json_reader.hpp"
#include "hb/instruments/clock.hpp"
#include "hb/instruments/coil_controller.hpp"
#include "hb/instruments/current_supply.hpp"

namespace hb::cage {

using instruments::Vec3;
using Mat3 = std::array<std::array<double, 3>, 3>;

struct CageCalibration {
  Mat3 coil_matrix_nT_per_A{};  // column j: the field one ampere in supply j makes
  Vec3 ambient_nT{};            // the field at the centre with every supply at 0 A
};

struct CageLimits {
  double current_limit_A = 2.0;  // |I| per supply
  double ramp_A_per_s = 2.0;     // slew of every current change, output on or going off
  double compliance_V = 20.0;    // the supplies' voltage limit
  double step_s = 0.05;          // one slew step: a change of at most ramp · step per axis
  // |MEAS:CURR − CURR| per axis below which status() reports settled.
  double settle_tolerance_A = 1e-4;
};

// The `cage` object of the configuration (docs/cage.md): {"coil_matrix_nT_per_A": 3×3,
// "ambient_nT": [3], "current_limit_A", "ramp_A_per_s", "compliance_V", "current_readback_rel"}.
// The calibration is optional (both keys or neither); unknown keys are refused.
struct CageConfig {
  std::optional<CageCalibration> calibration;
  CageLimits limits;
  // Standard uncertainty of the supplies' current readback as a gain (relative), for the
  // coil-system calibration's budget: the datasheet's readback accuracy over √3.
  double current_readback_rel = 0.0;
};
CageConfig cage_config_from_json(const common::JsonReader& j);

// K⁻¹; std::invalid_argument when K is singular (|det K| tiny relative to its entries).
Mat3 inverse(const Mat3& k);
Vec3 currents_for_field(const CageCalibration& c, const Vec3& field_nT);
Vec3 field_for_currents(const CageCalibration& c, const Vec3& current_A);
// The largest L such that every setpoint with |B_j| ≤ L on each axis needs no more than the
// current limit on any supply: L = min_k (I_max − |(K⁻¹a)_k|) / Σ_j |K⁻¹_kj|.
double field_limit_nT(const CageCalibration& c, double current_limit_A);

class SupplyCage final : public instruments::CoilController {
 public:
  // Brings the supplies to the safe state (reading where each one is, then ramping it to 0 A
  // and switching it off): InstrumentError when a supply cannot be reached. `supplies` are
  // x, y, z.
  SupplyCage(std::array<std::unique_ptr<instruments::CurrentSupply>, 3> supplies,
             const CageCalibration& calibration, const CageLimits& limits,
             instruments::Clock& clock);
  // The safe state again, as far as the supplies answer.
  ~SupplyCage() override;

  // "supply cage (<x model>, <y model>, <z model>)", serials "x/y/z".
  instruments::Identity identify() override;
  double field_limit_nT() override;
  // Checks finiteness, the field limit and every current against the limit before anything is
  // written; with the output on, slews the currents there (blocking, in steps of step_s on the
  // clock); with it off, remembers the currents for set_output(true).
  void set_field(const instruments::Vec3& setpoint_nT) override;
  // K · MEAS:CURR? + ambient.
  instruments::Vec3 read_field() override;
  instruments::Vec3 read_current_A() override;  // MEAS:CURR? of x, y, z
  // On: compliance, OUTP ON at 0 A, then a slew to the setpoint's currents. Off: the safe state.
  void set_output(bool enabled) override;
  // output_on when every supply's output is on; settled from MEAS:CURR against CURR;
  // remote and interlock_ok always (supplies have neither), faults 0. server_heartbeat counts
  // the status reads all three supplies answered, so it stops when one of them does.
  instruments::CoilStatus status() override;
  void reset_faults() override;  // nothing latches in a supply: does nothing
  // A supply has no watchdog (see above): both do nothing.
  void arm_watchdog(std::chrono::milliseconds timeout) override;
  void disarm_watchdog() override;

  // The currents themselves, without the calibration (the coil-system sweep): checked
  // against the current limit before anything is written, then slewed as set_field does.
  void set_currents_A(const Vec3& current_A);
  const CageLimits& limits() const { return limits_; }

  // Every current ramped to 0 A, then every output off. Tries all three supplies and throws
  // the first failure afterwards.
  void safe_state();
  const CageCalibration& calibration() const { return calibration_; }

 private:
  void slew_to(const Vec3& target_A);

  std::array<std::unique_ptr<instruments::CurrentSupply>, 3> supplies_;
  CageCalibration calibration_;
  CageLimits limits_;
  instruments::Clock& clock_;
  Vec3 commanded_A_{};  // what CURR was last set to
  Vec3 target_A_{};     // where the setpoint wants the currents
  bool output_on_ = false;
  std::uint16_t heartbeat_ = 0;
};

}  // namespace hb::cage
