#pragma once
// Uncertainties the paper's procedure should give, from the least-squares formulas alone.
// Tests compare a fit's reported σ and a simulated run's errors against these, so their
// tolerances come from the design and not from hand-picked constants (docs/calibration.md
// "Accuracy on simulated data").
#include <cstddef>
#include <optional>
#include <string>
#include <vector>

#include "hb/calib/fit.hpp"
#include "hb/calib/types.hpp"

namespace hb::calib {

// A step of a planned or recorded run, as far as a fit's design is concerned.
struct DesignPoint {
  Role role = Role::fit;
  Vec3 applied_nT = Vec3::Zero();
  std::size_t samples = kMinSamplesForWeights;  // per dwell
  std::string source;                           // for messages: "steps[1]"
};

// What a run of these steps lacks for `model`'s uncertainties to be finite, or nothing. A
// line of two levels (affine: four points) keeps no residual degree of freedom, so its σ can
// come only from the dwells' own sems, which the fits use only from kMinSamplesForWeights
// samples up. The recipe check refuses such a design; a recorded run that meets it anyway
// (sems of zero from a sensor quieter than a count) reports "not determined".
std::optional<std::string> uncertainty_shortfall(Model model,
                                                 const std::vector<DesignPoint>& points);

// What a run of these steps lacks for `model` to be fitted, in words ("needs a zero-field
// step", "needs at least 2 distinct non-zero single-axis levels on axis y (found 1)"), or
// nothing when it can be fitted. The recipe check and the fits ask the same question here.
std::optional<std::string> design_shortfall(Model model, const std::vector<DesignPoint>& points);

struct PaperDesign {
  std::vector<double> levels_nT;        // per axis, e.g. 500, 1000, …, 5000
  std::size_t samples_per_step = 0;     // N of each sweep dwell
  double sample_sigma_nT = 0.0;         // per-sample σ seen by the fit, see below
  std::size_t sessions = 0;             // zero-field power sessions (paper: 10)
  std::size_t samples_per_session = 0;  // paper: 10 Hz × 2 min = 1200
  double session_sigma_nT = 0.0;        // σ of the offset drawn at every power-up
};

struct PredictedSigmas {
  Vec3 B0_nT = Vec3::Zero();
  Mat3 b_ij_nT = Mat3::Zero();
  Vec3 b_nT = Vec3::Zero();
  Mat3 A = Mat3::Zero();
};

// Per-sample σ of a quantised reading of a noisy field on output axis i, as a dwell's spread
// shows it: with σ² = σ_noise² + σ_coil²·Σ_j A_ij², rounded_spread_variance_nT2 of σ, which is
// σ² + q²/12 once σ is not much below q (HMR2300: q = 6.667 nT, σ_noise = 5 nT).
Vec3 effective_sample_sigma_nT(double noise_sigma_nT, double quantum_nT, double coil_noise_sigma_nT,
                               const Mat3& A);
// What rounding leaves in a dwell mean on output axis i (rounding_sigma_nT), dithered by the
// sensor's and the coils' noise: the systematic part that effective_sample_sigma_nT's q²/12,
// averaged over N readings, does not hold when the noise is below a count.
Vec3 dwell_rounding_nT(double noise_sigma_nT, double quantum_nT, double coil_noise_sigma_nT,
                       const Mat3& A);

// σ_m = σ/√N per step mean; slope σ_m/√Sxx, intercept σ_m·√(1/n + x̄²/Sxx) (eq. 8–10);
// B0 √(σ_session²/n_s + σ²/(n_s·N_session)); b_ij adds the sweep session's own offset and
// B0's error, (σ_session² + σ²/N_session)(1 + 1/n_s); b_i adds that common term for all
// three j, 9× (see fit.cpp). The truth's A does not enter: the commanded field is the
// regressor and all noise, the coil's included, is in sample_sigma_nT. Throws CalibError for
// a design the fit would refuse (fewer than 2 distinct non-zero levels, no session, N = 0).
PredictedSigmas predict_paper_sigmas(const PaperDesign& design);

// A planned dwell as the prediction needs it.
struct PlannedDwell {
  Role role = Role::fit;
  Vec3 applied_nT = Vec3::Zero();
  std::size_t samples = 0;
  int session = -1;        // zero-field session number
  int power_session = -1;  // the power session it runs in
};

// What the prediction assumes of the sensor: its per-sample σ per axis (noise, counts and coil
// noise together, effective_sample_sigma_nT), the σ of the offset each power-up draws, and a
// typical A (the gains through which a corrected reading sees them).
struct NoiseModel {
  Vec3 sample_sigma_nT = Vec3::Constant(5.0);
  // What rounding leaves in every dwell mean however long it is (rounding_sigma_nT of the
  // noise that dithers it): 0 for a sensor noisier than about half a count.
  Vec3 rounding_nT = Vec3::Zero();
  double session_sigma_nT = 3.0;
  Mat3 A = Mat3::Identity();
};
// The variance of a planned dwell mean of `samples` readings under `noise`.
Vec3 dwell_mean_variance(const NoiseModel& noise, std::size_t samples);

struct Prediction {
  ParameterBudget budget;                 // the uncertainties a run of this plan reports
  bool validated = false;                 // the plan has validation dwells
  Vec3 validation_rms_nT = Vec3::Zero();  // expected RMS error of the validation vectors
  Vec3 floor_rms_nT = Vec3::Zero();       // the same corrected with the true parameters
};

// The uncertainties and validation errors a plan should give, from its design alone: the fit
// is run on data at their expectation (each power session's offset set so the zero-field
// sessions' spread is exactly the model's), so its budget is the one a run reports on average;
// the validation error's variance adds up the parameters' noise and, by running the same fit on
// one unit offset per power session and axis, how each session's offset reaches each vector.
// Throws CalibError for a plan the model cannot fit.
Prediction predict(Model model, const std::vector<PlannedDwell>& plan, const NoiseModel& noise,
                   const FitOptions& options);

}  // namespace hb::calib
