// The weighted least-squares problem of a paper line or an affine output axis, with its
// leave-one-out residuals.
#include <algorithm>
#include <cmath>
#include <limits>

#include <Eigen/Cholesky>

#include "fit_parts.hpp"

namespace hb::calib::fit_detail {

namespace {

constexpr double kInf = std::numeric_limits<double>::infinity();
// A step whose leverage is this close to 1 determines its own prediction: its
// leave-one-out error is unbounded (reported as +inf, never NaN).
constexpr double kMinOneMinusLeverage = 1e-12;

}  // namespace

LsProblem solve_ls(const Eigen::MatrixXd& X, const Eigen::VectorXd& y, const Eigen::VectorXd& w,
                   const std::vector<double>& sample_dof, bool weighted, bool always_scale) {
  const Eigen::Index n = X.rows(), p = X.cols();
  LsProblem r;
  const Eigen::MatrixXd G = X.transpose() * w.asDiagonal() * X;
  const Eigen::MatrixXd Ginv = G.ldlt().solve(Eigen::MatrixXd::Identity(p, p));
  r.L = Ginv * X.transpose() * w.asDiagonal();
  r.theta = r.L * y;
  r.residuals = y - X * r.theta;
  r.chi2 = (w.array() * r.residuals.array().square()).sum();
  r.loo.resize(n);
  for (Eigen::Index k = 0; k < n; ++k) {
    const double h = w(k) * (X.row(k) * Ginv * X.row(k).transpose()).value();
    r.loo(k) = 1.0 - h > kMinOneMinusLeverage ? r.residuals(k) / (1.0 - h) : kInf;
  }
  const double dof = static_cast<double>(n - p);
  if (weighted) {
    const bool misfit = dof > 0.0 && r.chi2 > dof + 3.0 * std::sqrt(2.0 * dof);
    if (dof > 0.0 && (always_scale || misfit)) {
      r.scale = r.chi2 / dof;
      r.dof = dof;
      r.scaled_for_misfit = misfit;
    } else {
      // Welch–Satterthwaite over the points for each parameter; the smallest is kept.
      for (Eigen::Index m = 0; m < p; ++m) {
        double var = 0.0, ws = 0.0;
        for (Eigen::Index k = 0; k < n; ++k) {
          const double t = r.L(m, k) * r.L(m, k) / w(k);
          var += t;
          ws += t * t / sample_dof[static_cast<std::size_t>(k)];
        }
        if (ws > 0.0) r.dof = std::min(r.dof, var * var / ws);
      }
    }
  } else {
    r.scale = dof > 0.0 ? r.chi2 / dof : kInf;
    r.dof = dof;
  }
  // inf·0 would be NaN: an unknown scale leaves exact zeros at zero.
  r.cov = Ginv.unaryExpr([&](double c) { return c == 0.0 ? 0.0 : r.scale * c; });
  return r;
}

double rms(double sum_of_squares, double count) {
  return count > 0.0 ? std::sqrt(sum_of_squares / count) : 0.0;
}

}  // namespace hb::calib::fit_detail
