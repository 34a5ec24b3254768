// The affine model: W = o + M·B over every field-on fit step, one LS problem per output axis.
#include <array>
#include <cmath>
#include <string>
#include <utility>
#include <vector>

#include "fit_parts.hpp"

namespace hb::calib::fit_detail {

namespace {

// Affine: output axis i over every point; θ(o_i, M_i·) = L_i · y, o in the B0 slots.
class AffinePropagator final : public Propagator {
 public:
  explicit AffinePropagator(const std::array<LsProblem, 3>& axes) : axes_(axes) {}
  ParamVector propagate(const std::vector<Vec3>& dy, const Vec3& dB0) const override {
    ParamVector J = ParamVector::Zero();
    for (int i = 0; i < 3; ++i) {
      Eigen::VectorXd d(static_cast<Eigen::Index>(dy.size()));
      for (std::size_t k = 0; k < dy.size(); ++k) d(static_cast<Eigen::Index>(k)) = dy[k](i);
      const Eigen::VectorXd t = axes_[static_cast<std::size_t>(i)].L * d;
      J(index_B0(i)) = t(0) + dB0(i);
      for (int c = 0; c < 3; ++c) J(index_A(i, c)) = t(1 + c);
    }
    return J;
  }

 private:
  const std::array<LsProblem, 3>& axes_;
};

}  // namespace

// W = o + M·B over every non-zero fit step (docs/calibration.md, beyond the paper). Zero-field
// steps give no row: the paper finds the field-on offset differs from B0 (its b), so o is the
// offset of the field-on steps alone. Session-referenced, each point is first moved to the
// sessions' mean offset (W − m_s + B0). Each output axis is its own 4-parameter LS problem on
// the same design [1, B]; the axes' noises are independent, so the fit's 12×12 covariance is
// block-diagonal.
FitResult fit_affine(const std::vector<Observation>& observations, const FitOptions& options) {
  std::vector<const Observation*> steps;
  for (const Observation& o : observations) {
    if (o.role != Role::fit || o.applied_nT.isZero(0.0)) continue;
    require_usable(o);
    steps.push_back(&o);
  }
  const Eigen::Index n = static_cast<Eigen::Index>(steps.size());
  constexpr int p = 4;
  const std::string too_few =
      "affine: needs non-zero fit steps at 4 or more points not on one plane, got " +
      std::to_string(n) + " step(s)";
  if (n < p) throw CalibError(too_few);
  // Columns scaled to unit max so the rank test and (XᵀWX)⁻¹ see a design of order 1.
  Eigen::MatrixXd X(n, p);
  for (Eigen::Index k = 0; k < n; ++k) {
    X(k, 0) = 1.0;
    X.block<1, 3>(k, 1) = steps[static_cast<std::size_t>(k)]->applied_nT.transpose();
  }
  Eigen::Vector4d col_scale = Eigen::Vector4d::Ones();
  for (int c = 1; c < p; ++c) {
    const double m = X.col(c).cwiseAbs().maxCoeff();
    col_scale(c) = m > 0.0 ? 1.0 / m : 1.0;
  }
  const Eigen::MatrixXd Xs = X * col_scale.asDiagonal();
  require_design(Model::affine, observations);
  const bool referenced = options.estimator == Estimator::session_referenced;
  const ZeroField z = zero_field(observations, referenced);
  std::vector<Point> points = reference_points(steps, z, options, Vec3::Zero());
  // y = W − m_s + B0 for a session-referenced point, W for the others.
  for (Point& pt : points)
    if (pt.session_referenced) pt.reference_nT -= z.B0_nT;
  std::vector<Diagnostic> sem_notes;
  settle_zero_sems(points, sem_notes);
  const bool weighted = all_sems_usable(points);
  const std::vector<double> point_dof = sample_dofs(points);

  // The calibration is set once the three axes are fitted.
  FitResult r{Calibration::affine(Vec3::Zero(), Mat3::Identity())};
  r.diagnostics = sem_notes;
  std::array<LsProblem, 3> axes;
  Vec3 offset, rss_axis = Vec3::Zero();
  Mat3 M;
  Eigen::Matrix<double, kAffineParameters, kAffineParameters> cov;
  cov.setZero();
  double ss_loo = 0.0;
  for (int i = 0; i < 3; ++i) {
    Eigen::VectorXd w(n), y(n);
    for (Eigen::Index k = 0; k < n; ++k) {
      const Point& pt = points[static_cast<std::size_t>(k)];
      const double sem = pt.sem_nT(i);
      w(k) = weighted ? 1.0 / (sem * sem) : 1.0;
      y(k) = pt.o->stats.mean_nT(i) - pt.reference_nT(i);
    }
    LsProblem f = solve_ls(Xs, y, w, point_dof, weighted, true);
    // Back to nT units: θ = S·θ_s, L = S·L_s, C = S·C_s·S.
    f.theta = col_scale.asDiagonal() * f.theta;
    f.L = col_scale.asDiagonal() * f.L;
    f.cov = col_scale.asDiagonal() * f.cov * col_scale.asDiagonal();
    rss_axis(i) = f.residuals.squaredNorm();
    ss_loo += f.loo.squaredNorm();
    offset(i) = f.theta(0);
    M.row(i) = f.theta.tail<3>().transpose();
    CovarianceComponent c =
        component(std::string("affine fit of output ") + axis_name(i), 'A', f.dof);
    // Parameter index of o_i is i, of M_ic is 3 + 3i + c (FitResult::covariance), and
    // index_B0 / index_A in the budget.
    const std::array<int, p> idx = {i, 3 + 3 * i, 4 + 3 * i, 5 + 3 * i};
    const std::array<int, p> pidx = {index_B0(i), index_A(i, 0), index_A(i, 1), index_A(i, 2)};
    for (int a = 0; a < p; ++a)
      for (int b = 0; b < p; ++b) {
        cov(idx[a], idx[b]) = f.cov(a, b);
        c.covariance(pidx[a], pidx[b]) = f.cov(a, b);
      }
    if (std::isinf(f.scale)) c.undetermined = {pidx.begin(), pidx.end()};
    r.components.push_back(c);
    axes[static_cast<std::size_t>(i)] = std::move(f);
  }

  r.calibration = Calibration::affine(offset, M);
  r.estimator = options.estimator;
  r.covariance = cov;
  const AffinePropagator prop(axes);
  add_common_components(
      {z, points, prop, [](const Point& pt) { return pt.session_referenced ? 1.0 : 0.0; }, 0.0, M,
       options},
      r);
  set_sigmas(r, false);
  r.session_means_nT = z.session_means_nT;
  r.session_spread_sd_nT = z.spread_sd_nT;
  for (int i = 0; i < 3; ++i) r.residual_rms_axis_nT(i) = rms(rss_axis(i), static_cast<double>(n));
  r.loo_cv_rms_nT = rms(ss_loo, 3.0 * static_cast<double>(n));
  r.n_steps_used = steps.size();
  pool_noise(r, observations);
  common_diagnostics(z, points, options, r);
  check_repeats(observations, r);
  return r;
}

}  // namespace hb::calib::fit_detail
