#pragma once
// Fitting the models of docs/calibration.md to a run's step statistics.
#include <cstddef>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include "hb/calib/calibration.hpp"
#include "hb/calib/step_stats.hpp"
#include "hb/calib/uncertainty.hpp"

namespace hb::calib {

struct Observation {
  Role role = Role::fit;
  Vec3 applied_nT = Vec3::Zero();  // commanded field B
  StepStats stats;                 // of the measured W
  int session = -1;                // power session of a zero-field dwell; < 0: a session of its own
  // The power session the dwell ran in (a power cycle starts a new one; the steps before the
  // first are in the run's first); < 0: unknown.
  int power_session = -1;
  int step = -1;  // the plan index, for diagnostics; < 0: none
};

// The station's Type-B standard uncertainties (k = 1), docs/calibration.md says what each
// does to which parameter.
struct StationTerms {
  double coil_constant_rel = 0.0;          // of the field each coil axis makes, relative
  double orthogonality_deg = 0.0;          // of the angle between each pair of coil axes
  double residual_field_nT = 0.0;          // of the field left at every setpoint, per axis
  double reference_magnetometer_nT = 0.0;  // of each applied field, per axis and dwell
  double mounting_alignment_deg = 0.0;     // of the sensor's rotation about each coil axis
  double homogeneity_rel = 0.0;  // of the field over the sensor's volume and position, per axis
  double coil_drift_rel = 0.0;   // of the coil constant's drift since the reference's calibration
  double temperature_scale_rel = 0.0;  // of each sensor axis's gain at another temperature
  double temperature_offset_nT = 0.0;  // of each sensor axis's offset at another temperature
  // The sensor's power-up repeatability to assume when the run has a single zero-field
  // session and cannot measure it.
  std::optional<double> sensor_repeatability_nT;
};

struct FitOptions {
  Estimator estimator = Estimator::session_referenced;
  StationTerms station;
};

// Something a reader of the calibration must know.
struct Diagnostic {
  std::string code;  // single_session | sweep_without_session_zero | lack_of_fit | ...
  std::string message;
  int step = -1;  // the plan index it concerns; < 0: none
};

// A sem from N samples has a relative sd of about 1/√(2(N − 1)): 24 % at N = 10, 50 % at 3.
// Weights from so noisy a sem bias the line towards the points whose sd came out low, so below
// 10 samples per dwell the fits take the noise as unknown and evaluate it from the residuals.
inline constexpr std::size_t kMinSamplesForWeights = 10;

// Parameter order of FitResult::covariance (affine): o_x, o_y, o_z, then M row by row.
constexpr int kAffineParameters = 12;

struct FitResult {
  Calibration calibration;
  // 1σ uncertainties. Affine: B0_sigma_nT is σ(o), A_sigma is σ(M), b terms are zero.
  Vec3 B0_sigma_nT = Vec3::Zero();
  Vec3 b_sigma_nT = Vec3::Zero();
  Mat3 b_ij_sigma_nT = Mat3::Zero();
  Mat3 A_sigma = Mat3::Zero();
  // Zero field (paper Fig. 1): one mean per power session, in order of first appearance,
  // and their sample standard deviation (0 with a single session).
  std::vector<Vec3> session_means_nT = {};
  Vec3 session_spread_sd_nT = Vec3::Zero();
  // Paper models: RMS residual of the line fit of output i against input j (eq. 8–10).
  Mat3 residual_rms_nT = Mat3::Zero();
  // Affine: the 12×12 parameter covariance (order above).
  std::optional<Eigen::Matrix<double, kAffineParameters, kAffineParameters>> covariance = {};
  // RMS of W − forward(B) per output axis over the field-on steps the fit used.
  Vec3 residual_rms_axis_nT = Vec3::Zero();
  // Leave-one-step-out prediction error, RMS over steps and axes; +inf when some step
  // cannot be predicted without itself (as many steps as parameters).
  double loo_cv_rms_nT = 0.0;
  std::size_t n_steps_used = 0;

  Estimator estimator = Estimator::session_referenced;
  // The uncertainty budget: every source's covariance over the parameters with its dof. The
  // 1σ figures above are the square roots of its determined total.
  std::vector<CovarianceComponent> components = {};
  // The sensor's power-up repeatability (σ of the offset redrawn at each power-up): the
  // zero-field sessions' spread with K − 1 dof, or the station's value; none when neither.
  std::optional<Vec3> repeatability_sd_nT = {};
  double repeatability_dof = kInfiniteDof;
  // Per-sample noise pooled over the dwells used (within-dwell sd), and its dof.
  Vec3 sample_sd_nT = Vec3::Zero();
  double sample_sd_dof = 0.0;
  std::vector<Diagnostic> diagnostics = {};
};

// Fits `model` to the observations. Paper models use the zero-field steps for B0 and the
// single-axis fit steps for b_ij and A; affine uses every non-zero fit step. Check and
// validation steps are never used. Throws CalibError when the data cannot support the model.
FitResult fit(Model model, const std::vector<Observation>& observations,
              const FitOptions& options = {});

// What a reading corrected by this fit carries besides the parameters: `noise_var_nT2` and
// its dof (a dwell's sem², or one sample's variance) and the fit's power-up repeatability.
ReadingTerms reading_terms(const FitResult& fit, const Vec3& noise_var_nT2, double noise_dof);

}  // namespace hb::calib
