// The paper's models (`paper`, `paper-no-b`): a line per output axis i and excitation axis j
// over the single-axis sweeps, B0 from the zero-field sessions.
#include <array>
#include <cmath>
#include <cstdio>
#include <string>
#include <vector>

#include "fit_parts.hpp"

namespace hb::calib::fit_detail {

namespace {

// Paper: line (i, j) over the points of sweep j; θ(b_ij, a_ij) = L_ij · y.
class LinePropagator final : public Propagator {
 public:
  LinePropagator(const std::array<std::vector<std::size_t>, 3>& sweep_points,
                 const std::array<std::array<LsProblem, 3>, 3>& lines)
      : sweep_points_(sweep_points), lines_(lines) {}
  ParamVector propagate(const std::vector<Vec3>& dy, const Vec3& dB0) const override {
    ParamVector J = ParamVector::Zero();
    for (int i = 0; i < 3; ++i) J(index_B0(i)) = dB0(i);
    for (int j = 0; j < 3; ++j) {
      const auto& pts = sweep_points_[static_cast<std::size_t>(j)];
      for (int i = 0; i < 3; ++i) {
        Eigen::VectorXd d(static_cast<Eigen::Index>(pts.size()));
        for (std::size_t k = 0; k < pts.size(); ++k)
          d(static_cast<Eigen::Index>(k)) = dy[pts[k]](i);
        const Eigen::VectorXd t = lines_[i][j].L * d;
        J(index_b(i, j)) = t(0);
        J(index_A(i, j)) = t(1);
      }
    }
    return J;
  }

 private:
  const std::array<std::vector<std::size_t>, 3>& sweep_points_;
  const std::array<std::array<LsProblem, 3>, 3>& lines_;
};

}  // namespace

FitResult fit_paper(Model model, const std::vector<Observation>& observations,
                    const FitOptions& options) {
  require_design(model, observations);
  const bool referenced = options.estimator == Estimator::session_referenced;
  const ZeroField z = zero_field(observations, referenced);
  // Single-axis fit steps per excitation axis j: B_j ≠ 0 and the other two exactly 0.
  std::vector<const Observation*> sweep_obs;
  std::array<std::vector<std::size_t>, 3> sweep_points;
  for (const Observation& o : observations) {
    if (o.role != Role::fit) continue;
    require_usable(o);
    for (int j = 0; j < 3; ++j) {
      const int j1 = (j + 1) % 3, j2 = (j + 2) % 3;
      if (o.applied_nT(j) != 0.0 && o.applied_nT(j1) == 0.0 && o.applied_nT(j2) == 0.0) {
        sweep_points[static_cast<std::size_t>(j)].push_back(sweep_obs.size());
        sweep_obs.push_back(&o);
      }
    }
  }
  std::vector<Point> points = reference_points(sweep_obs, z, options, z.B0_nT);
  std::vector<Diagnostic> sem_notes;
  settle_zero_sems(points, sem_notes);
  const bool weighted = all_sems_usable(points);
  const std::vector<double> point_dof = sample_dofs(points);

  // The calibration is set once the lines are fitted; the budget's components come first.
  FitResult r{Calibration::affine(Vec3::Zero(), Mat3::Identity())};
  r.diagnostics = sem_notes;
  std::array<std::array<LsProblem, 3>, 3> lines;
  Mat3 A, b_ij, residual_rms;
  Vec3 ss_axis = Vec3::Zero();
  double ss_loo = 0.0, n_loo = 0.0;
  for (int j = 0; j < 3; ++j) {
    const auto& pts = sweep_points[static_cast<std::size_t>(j)];
    const auto n = static_cast<Eigen::Index>(pts.size());
    Eigen::MatrixXd X(n, 2);
    std::vector<double> dof;
    for (Eigen::Index k = 0; k < n; ++k) {
      X(k, 0) = 1.0;
      X(k, 1) = points[pts[static_cast<std::size_t>(k)]].o->applied_nT(j);
      dof.push_back(point_dof[pts[static_cast<std::size_t>(k)]]);
    }
    for (int i = 0; i < 3; ++i) {
      Eigen::VectorXd y(n), w(n);
      for (Eigen::Index k = 0; k < n; ++k) {
        const Point& p = points[pts[static_cast<std::size_t>(k)]];
        y(k) = p.o->stats.mean_nT(i) - p.reference_nT(i);
        const double sem = p.sem_nT(i);
        w(k) = weighted ? 1.0 / (sem * sem) : 1.0;
      }
      LsProblem& f = lines[i][j];
      f = solve_ls(X, y, w, dof, weighted, false);
      b_ij(i, j) = f.theta(0);
      A(i, j) = f.theta(1);
      residual_rms(i, j) = rms(f.residuals.squaredNorm(), static_cast<double>(n));
      ss_axis(i) += f.residuals.squaredNorm();
      ss_loo += f.loo.squaredNorm();
      n_loo += static_cast<double>(n);
      const std::string line = std::string("line ") + axis_name(i) + " from " + axis_name(j);
      CovarianceComponent c = component(line, 'A', f.dof);
      c.covariance(index_b(i, j), index_b(i, j)) = f.cov(0, 0);
      c.covariance(index_b(i, j), index_A(i, j)) = f.cov(0, 1);
      c.covariance(index_A(i, j), index_b(i, j)) = f.cov(1, 0);
      c.covariance(index_A(i, j), index_A(i, j)) = f.cov(1, 1);
      if (std::isinf(f.scale)) {
        // Kept infinite in the 1σ figures, as the line reports it.
        c.undetermined = {index_b(i, j), index_A(i, j)};
        r.diagnostics.push_back({"not_determined",
                                 line + ": two levels and no known noise (no sem): its "
                                        "uncertainty is not determined",
                                 -1});
      }
      if (f.scaled_for_misfit) {
        char text[160];
        std::snprintf(text, sizeof text,
                      "%s: chi2 %.1f for %d dof, beyond what the noise explains; its "
                      "uncertainty is scaled by sqrt(chi2/dof) = %.2f",
                      line.c_str(), f.chi2, static_cast<int>(n - 2), std::sqrt(f.scale));
        r.diagnostics.push_back({"lack_of_fit", text, -1});
      }
      r.components.push_back(c);
    }
  }

  r.calibration = Calibration::from_b_ij(model, z.B0_nT, b_ij, A);
  r.estimator = options.estimator;
  const LinePropagator prop(sweep_points, lines);
  add_common_components(
      {z, points, prop, [](const Point& p) { return p.session_referenced ? 0.0 : -1.0; }, 1.0, A,
       options},
      r);
  set_sigmas(r, true);
  r.session_means_nT = z.session_means_nT;
  r.session_spread_sd_nT = z.spread_sd_nT;
  r.residual_rms_nT = residual_rms;
  const double n_sweep = static_cast<double>(points.size());
  for (int i = 0; i < 3; ++i) r.residual_rms_axis_nT(i) = rms(ss_axis(i), n_sweep);
  r.loo_cv_rms_nT = rms(ss_loo, n_loo);
  r.n_steps_used = z.n_steps + points.size();
  pool_noise(r, observations);
  common_diagnostics(z, points, options, r);
  check_repeats(observations, r);
  return r;
}

}  // namespace hb::calib::fit_detail
