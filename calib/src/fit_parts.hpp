#pragma once
// The parts of calib::fit the models share, private to calib/src: the zero-field sessions and
// the points referenced to them (fit_inputs.cpp), the weighted least-squares problem
// (fit_least_squares.cpp), the uncertainty budget's common sources (fit_budget.cpp) and the
// diagnostics (fit_diagnostics.cpp). Each model's fit is its own file: fit_paper.cpp,
// fit_affine.cpp.
#include <cstddef>
#include <functional>
#include <map>
#include <string>
#include <vector>

#include <Eigen/Core>

#include "hb/calib/fit.hpp"

namespace hb::calib::fit_detail {

// "step at (x, y, z) nT"; where_step puts the step's index first when it has one.
std::string where(const Observation& o);
std::string where_step(const Observation& o);
// CalibError for a step without a valid sample or with non-finite figures.
void require_usable(const Observation& o);

// A zero-field mean: one power session's (paper eq. 1–3), or the dwells of one group.
struct SessionMean {
  Vec3 weighted_sum_nT = Vec3::Zero();
  Vec3 var_of_sum = Vec3::Zero();  // Σ n_k² sem_k²
  double n = 0.0;
  int first_step = -1;
  Vec3 mean() const { return weighted_sum_nT / n; }
  Vec3 sem() const { return var_of_sum.cwiseSqrt() / n; }
  void add(const Observation& o) {
    // Dwells of one session are one average, weighted by their sample counts.
    const double k = static_cast<double>(o.stats.n);
    weighted_sum_nT += k * o.stats.mean_nT;
    var_of_sum += (k * k) * o.stats.sem_nT.cwiseAbs2();
    n += k;
    if (first_step < 0) first_step = o.step;
  }
};

struct ZeroField {
  Vec3 B0_nT = Vec3::Zero();
  Vec3 B0_sigma_nT = Vec3::Zero();
  std::vector<Vec3> session_means_nT;
  Vec3 spread_sd_nT = Vec3::Zero();
  std::size_t n_steps = 0;
  std::size_t K = 0;                            // sessions
  double single_n = 0.0;                        // samples of the one session when K == 1
  std::map<int, SessionMean> by_power_session;  // for referencing the sweeps
};

// Paper eq. 1–3 and Fig. 1: each session's mean, then the mean of the session means. The
// session-referenced estimator groups the dwells by the power session they ran in (dwells
// of one power-up share its offset, whatever their zero-field block said); the paper's groups
// them by their zero-field session number.
ZeroField zero_field(const std::vector<Observation>& observations, bool by_power_session);

// A field-on dwell of a fit and what its y was referenced to.
struct Point {
  const Observation* o = nullptr;
  // The zero-field mean of its own power session (session-referenced), else B0 or nothing.
  bool session_referenced = false;
  Vec3 reference_nT = Vec3::Zero();
  // The standard error its weight comes from: the dwell's own, but see settle_zero_sems.
  Vec3 sem_nT = Vec3::Zero();
};

CovarianceComponent component(std::string source, char type, double dof = kInfiniteDof);

// Points are weighted by 1/sem² only when every point has a standard error on every axis
// from at least kMinSamplesForWeights samples; otherwise the noise is taken as unknown
// (design.hpp says why the limit).
bool all_sems_usable(const std::vector<Point>& points);
// A standard error of 0 on an axis (every reading one count) is replaced by the median of the
// other points' on that axis, and said so in `diagnostics` (fit_inputs.cpp says when).
void settle_zero_sems(std::vector<Point>& points, std::vector<Diagnostic>& diagnostics);
// The points of `obs`, referenced to their power session's zero-field mean where the
// estimator is session-referenced and the session has one, else to `fallback_nT`.
std::vector<Point> reference_points(const std::vector<const Observation*>& obs, const ZeroField& z,
                                    const FitOptions& options, const Vec3& fallback_nT);
// Each point's N − 1 (at least 1): the dof of its standard error.
std::vector<double> sample_dofs(const std::vector<Point>& points);
// The recipe check and the fit refuse the same designs (design.hpp).
void require_design(Model model, const std::vector<Observation>& observations);

// A weighted least-squares problem y = X·θ on the dwells of one line (paper) or of one output
// axis (affine), kept with its solution operator L = (XᵀWX)⁻¹XᵀW: every source of
// uncertainty that moves the points' y by δy moves θ by L·δy.
struct LsProblem {
  Eigen::MatrixXd L;          // p × n
  Eigen::MatrixXd cov;        // p × p, scaled
  Eigen::VectorXd theta;      // p
  Eigen::VectorXd residuals;  // n
  Eigen::VectorXd loo;        // n, leave-one-out residuals
  double scale = 1.0;         // +inf: not determined
  double dof = kInfiniteDof;  // of cov
  bool scaled_for_misfit = false;
  double chi2 = 0.0;
};

// Weighted: covariance (XᵀWX)⁻¹, exact when the sems are; its dof are then those of the sems
// (Welch–Satterthwaite over the points, N_k − 1 each). `misfit_scaling` (the paper lines)
// scales it by the reduced χ² only when χ² exceeds its expectation by 3σ (dof + 3√(2·dof)), a
// misfit the sems do not explain: scaling whenever χ²/dof > 1 would inflate σ by ~8 % on
// average for a 10-level line with exact sems. `always_scale` (affine, whose pooled single-
// and multi-axis dwells meet the paper's b switching on per axis) scales by χ²/(n − p)
// always. Scaled or unweighted, the dof are n − p; unweighted with n = p: unknown (+inf).
LsProblem solve_ls(const Eigen::MatrixXd& X, const Eigen::VectorXd& y, const Eigen::VectorXd& w,
                   const std::vector<double>& sample_dof, bool weighted, bool always_scale);
// √(sum_of_squares / count), 0 for no count.
double rms(double sum_of_squares, double count);

// What the models share once their LS problems are solved: turning a perturbation of the
// points' y (one Vec3 per point, per output axis) into a perturbation of θ.
class Propagator {
 public:
  virtual ~Propagator() = default;
  virtual ParamVector propagate(const std::vector<Vec3>& dy, const Vec3& dB0_slot) const = 0;
};

// The budget's sources common to the models (docs/calibration.md "Uncertainty budget"): the
// zero-field sessions, the session offsets of points referenced to B0, the session
// references of the others, and the station's Type-B terms. `b0_weight_in_y` is how y of a
// point depends on B0: −1 for a paper line referenced to B0 (y = W − B0), +1 for an affine
// point referenced to its session (y = W − m_s + B0), else 0. `b0_slot` is 1 when the first
// three parameters are B0 itself (paper), 0 when they are a fitted offset (affine).
struct Sources {
  const ZeroField& z;
  const std::vector<Point>& points;
  const Propagator& prop;
  std::function<double(const Point&)> b0_weight_in_y;
  double b0_slot;
  const Mat3& A;
  const FitOptions& options;
};

void add_common_components(const Sources& s, FitResult& r);
// The 1σ figures of FitResult: square roots of the determined total.
void set_sigmas(FitResult& r, bool has_b);

// The sample standard deviation pooled over the zero-field and fit dwells.
void pool_noise(FitResult& r, const std::vector<Observation>& observations);
// Dwells at the same field in the same power session must agree within their noise: a
// difference beyond 4σ after a sweep has come back (an up-down sweep) is hysteresis, or drift.
void check_repeats(const std::vector<Observation>& observations, FitResult& r);
// What the models say alike: no zero-field session, a single one, a sweep without its own.
void common_diagnostics(const ZeroField& z, const std::vector<Point>& points,
                        const FitOptions& options, FitResult& r);

// The models' fits (fit_paper.cpp, fit_affine.cpp).
FitResult fit_paper(Model model, const std::vector<Observation>& observations,
                    const FitOptions& options);
FitResult fit_affine(const std::vector<Observation>& observations, const FitOptions& options);

}  // namespace hb::calib::fit_detail
