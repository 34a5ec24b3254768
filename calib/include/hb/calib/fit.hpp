#pragma once
// Fitting the models of docs/calibration.md to a run's step statistics.
#include <cstddef>
#include <optional>
#include <string_view>
#include <vector>

#include "hb/calib/calibration.hpp"
#include "hb/calib/step_stats.hpp"

namespace hb::calib {

enum class Role {
  zero_field,  // (0,0,0) dwell of one power session: B0 (paper eq. 1–3)
  fit,         // a dwell the fits use
  check,       // measured and reported, used by no fit
  validation,  // a Table-1 vector, held out of every fit
};

// "zero_field", "fit", "check", "validation": the names stored with every step.
const char* to_string(Role role);
std::optional<Role> role_from_string(std::string_view name);

struct Observation {
  Role role = Role::fit;
  Vec3 applied_nT = Vec3::Zero();  // commanded field B
  StepStats stats;                 // of the measured W
  int session = -1;                // power session of a zero-field dwell; < 0: a session of its own
};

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
};

// Fits `model` to the observations. Paper models use the zero-field steps for B0 and the
// single-axis fit steps for b_ij and A; affine uses every non-zero fit step. Check and
// validation steps are never used. Throws CalibError when the data cannot support the model.
FitResult fit(Model model, const std::vector<Observation>& observations);

}  // namespace hb::calib
