#pragma once
// The simulated bench's one physics model (docs/simulation.md). Every simulated instrument,
// in-process or behind the real protocols in `bench sim`, is a view of one SimWorld, so the
// sensor sees the field the coils make. Device models are thread-safe (one mutex per world):
// `bench sim` serves Modbus clients and the pty sensor from different threads.
#include <array>
#include <cstdint>
#include <memory>
#include <mutex>
#include <optional>
#include <random>
#include <string>
#include <vector>

#include "hb/instruments/clock.hpp"
#include "hb/instruments/simulator_identity.hpp"
#include "hb/instruments/types.hpp"
#include "hb/sim/faults.hpp"

namespace hb::sim {

using instruments::Vec3;
using Mat3 = std::array<std::array<double, 3>, 3>;

// How the simulated sensor moves with its own temperature T (docs/simulation.md): about T_ref,
// B0_i(T) = B0_i + offset_i·(T − T_ref) and row i of A scaled by 1 + scale_i·1e-6·(T − T_ref).
struct TempcoTruth {
  Vec3 offset_nT_per_C{0.0, 0.0, 0.0};
  Vec3 scale_ppm_per_C{0.0, 0.0, 0.0};
  double T_ref_C = 23.0;
};

// Truth of the simulated sensor: W = B0 + δ_session + Σ_j b_ij·[B_j ≠ 0] + A·B + noise.
struct SensorTruth {
  std::string serial = "SIM-0001";
  std::string model = "HMR2300R";
  std::string firmware = instruments::kSimulatedSensorFirmware;
  Vec3 B0_nT{-622.685, 1320.20, -444.481};
  // b_ij: extra shift on output axis i from input on axis j. Default: the paper's row sums
  // b_i split evenly over j (the paper prints only b_i).
  Mat3 b_ij_nT{{{-10.4907 / 3, -10.4907 / 3, -10.4907 / 3},
                {-38.4925 / 3, -38.4925 / 3, -38.4925 / 3},
                {-11.0261 / 3, -11.0261 / 3, -11.0261 / 3}}};
  Mat3 A{{{0.9599, -0.0209, -0.0065}, {0.0020, 0.9476, -0.0040}, {0.0011, 0.0561, 0.9657}}};
  double noise_nT = 5.0;          // white, per axis per sample
  double session_sigma_nT = 3.0;  // δ_session, a new draw at every power-up
  bool quantize = true;           // to HMR2300 counts, 100 000 / 15 000 nT
  // |B_j| above this counts as "a field is applied on j" for the b term. Well above the
  // coils' 0.5 nT residual noise at zero, well below the smallest 500 nT level.
  double b_threshold_nT = 10.0;
  TempcoTruth tempco;
};

// The simulated temperature chamber (docs/simulation.md): the working setpoint moves towards
// the setpoint at the ramp rate, the air follows it with a first-order lag, and the DUT follows
// the air with its own. Stopped, the air relaxes to the room's temperature.
struct ChamberParams {
  std::string model = "SIM-CHAMBER";
  std::string serial = "SIM-CH-0001";
  double tau_s = 120.0;      // air behind the working setpoint
  double dut_tau_s = 300.0;  // the DUT's mount behind the air
  double ambient_C = 23.0;   // the room, and where a stopped chamber drifts
  double noise_C = 0.01;     // rms of each probe's reading
  double min_C = -70.0;      // the controller's own setpoint range
  double max_C = 180.0;
  double ramp_C_per_min = 3.0;    // at power-up
  double deviation_band_C = 0.5;  // at power-up
};

struct CoilParams {
  std::string model = "VMS-12";
  std::string serial = instruments::kSimulatedCoilSerial;
  double tau_s = 0.3;     // first-order lag of the closed loop
  double noise_nT = 0.5;  // residual field noise, rms per axis
  double coil_constant_nT_per_A = 90000.0;
  double current_limit_A = 2.0;
  double field_limit_nT = 100000.0;
  double settle_tolerance_nT = 5.0;
  double coil_resistance_ohm = 4.0;  // for the voltage readback only
};

// Truth of the simulated supply cage (docs/cage.md): three bipolar supplies, each driving one
// coil whose current lags its setpoint by L/R, and the field B = K·I + B_ambient they make. The
// default K is a cage of about 90 µT/A per axis with cross-coupling of a few per mille, and the
// ambient field is a laboratory's share of the Earth's.
struct CageTruth {
  Mat3 coil_matrix_nT_per_A{
      {{90000.0, 420.0, -310.0}, {250.0, 88500.0, 380.0}, {-180.0, 520.0, 91200.0}}};
  Vec3 ambient_nT{18500.0, -2400.0, 43800.0};
  double tau_s = 0.05;                // L/R of each coil
  double resistance_ohm = 4.0;        // of each coil, for MEAS:VOLT?
  double current_noise_A = 2e-6;      // rms of MEAS:CURR? per reading
  double supply_max_current_A = 3.0;  // what a supply accepts at all (-222 beyond)
  // The ambient field's drift, as an unshielded cage sees the Earth's field move: a swing of
  // drift_swing_nT peak to peak per axis over drift_period_s (a day by default), in phase on
  // every axis from t = 0, plus white noise of drift_noise_nT on every evaluation.
  Vec3 drift_swing_nT{0.0, 0.0, 0.0};
  double drift_period_s = 86400.0;
  double drift_noise_nT = 0.0;
};

// Truth of the simulated reference magnetometer at the cage's centre.
struct ReferenceTruth {
  std::string serial = "SIM-REF-0001";
  double noise_nT = 0.2;  // white, per axis per reading
  // Its own calibration error, what its certificate's uncertainty covers: a reading is
  // (1 + scale_error_rel) · B + offset_nT per axis, plus the noise.
  Vec3 offset_nT{0.0, 0.0, 0.0};
  Vec3 scale_error_rel{0.0, 0.0, 0.0};
};

struct SimConfig {
  std::uint64_t seed = 1;
  SensorTruth sensor;
  CoilParams coil;
  CageTruth cage;
  ReferenceTruth reference;
  ChamberParams chamber;
  std::vector<FaultSpec> faults;  // scheduled fault injection (faults.hpp)
};

}  // namespace hb::sim
