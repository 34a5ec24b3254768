#include "hb/calib/fit.hpp"

#include <array>
#include <cmath>
#include <cstdio>
#include <limits>
#include <map>
#include <set>
#include <string>

#include <Eigen/Cholesky>

#include "hb/calib/design.hpp"

namespace hb::calib {
namespace {

constexpr double kInf = std::numeric_limits<double>::infinity();
// A step whose leverage is this close to 1 determines its own prediction: its
// leave-one-out error is unbounded (reported as +inf, never NaN).
constexpr double kMinOneMinusLeverage = 1e-12;

std::string where(const Observation& o) {
  char text[96];
  std::snprintf(text, sizeof text, "step at (%g, %g, %g) nT", o.applied_nT.x(), o.applied_nT.y(),
                o.applied_nT.z());
  return text;
}

void require_usable(const Observation& o) {
  const StepStats& s = o.stats;
  if (s.n == 0) throw CalibError(where(o) + ": no valid sample");
  if (!o.applied_nT.allFinite() || !s.mean_nT.allFinite() || !s.sem_nT.allFinite() ||
      (s.sem_nT.array() < 0.0).any()) {
    throw CalibError(where(o) + ": non-finite field, mean or standard error");
  }
}

// Weights are 1/sem² only when every step used has a standard error for every axis; a
// zero sem (a one-sample step, or noise-free data) means the noise is unknown.
bool all_sems_positive(const std::vector<const Observation*>& steps) {
  for (const Observation* o : steps) {
    if ((o->stats.sem_nT.array() <= 0.0).any()) return false;
  }
  return true;
}

struct ZeroField {
  Vec3 B0_nT = Vec3::Zero();
  Vec3 B0_sigma_nT = Vec3::Zero();
  std::vector<Vec3> session_means_nT;
  Vec3 spread_sd_nT = Vec3::Zero();
  std::size_t n_steps = 0;
};

// Paper eq. 1–3 and Fig. 1: each power session's mean, then the mean of the session means.
ZeroField zero_field(const std::vector<Observation>& observations) {
  struct Session {
    Vec3 weighted_sum_nT = Vec3::Zero();
    Vec3 var_of_sum = Vec3::Zero();  // Σ n_k² sem_k²
    double n = 0.0;
  };
  std::vector<Session> sessions;
  std::map<int, std::size_t> index_of;
  ZeroField z;
  for (const Observation& o : observations) {
    if (o.role != Role::zero_field) continue;
    require_usable(o);
    if (!o.applied_nT.isZero(0.0)) throw CalibError("zero-field " + where(o) + " is not at 0");
    std::size_t k = sessions.size();
    if (o.session >= 0) {
      const auto [it, inserted] = index_of.try_emplace(o.session, k);
      k = it->second;
      if (inserted) sessions.emplace_back();
    } else {
      sessions.emplace_back();
    }
    // Dwells of one session are one average, weighted by their sample counts.
    const double n = static_cast<double>(o.stats.n);
    sessions[k].weighted_sum_nT += n * o.stats.mean_nT;
    sessions[k].var_of_sum += (n * n) * o.stats.sem_nT.cwiseAbs2();
    sessions[k].n += n;
    ++z.n_steps;
  }
  if (sessions.empty()) return z;
  for (const Session& s : sessions) z.session_means_nT.push_back(s.weighted_sum_nT / s.n);
  const double ns = static_cast<double>(sessions.size());
  for (const Vec3& m : z.session_means_nT) z.B0_nT += m;
  z.B0_nT /= ns;
  if (sessions.size() > 1) {
    Vec3 ss = Vec3::Zero();
    for (const Vec3& m : z.session_means_nT) ss += (m - z.B0_nT).cwiseAbs2();
    z.spread_sd_nT = (ss / (ns - 1.0)).cwiseSqrt();
    // The spread contains the power-up offsets as well as the noise of each mean.
    z.B0_sigma_nT = z.spread_sd_nT / std::sqrt(ns);
  } else {
    z.B0_sigma_nT = sessions[0].var_of_sum.cwiseSqrt() / sessions[0].n;
  }
  return z;
}

struct LineFit {
  double intercept = 0.0, slope = 0.0;
  double intercept_sigma = 0.0, slope_sigma = 0.0;
  std::vector<double> residuals, loo_residuals;
};

// Straight line y = intercept + slope·x (paper eq. 8–10). Weighted: covariance (XᵀWX)⁻¹,
// which is exact when the sems are; it is scaled by the reduced χ² only when χ² exceeds its
// expectation by 3σ (dof + 3√(2·dof)), a misfit the sems do not explain. Scaling whenever
// χ²/dof > 1 would inflate σ by ~8% on average for a 10-level line with exact sems, and
// always scaling would make the 3σ interval a Student-t one (98.3% for 8 dof).
// Unweighted: σ̂²(XᵀX)⁻¹ with σ̂² = RSS/(n − 2), +inf when n = 2.
LineFit fit_line(const std::vector<double>& x, const std::vector<double>& y,
                 const std::vector<double>& w, bool weighted) {
  const std::size_t n = x.size();
  double S = 0.0, Sx = 0.0, Sy = 0.0;
  for (std::size_t k = 0; k < n; ++k) {
    S += w[k];
    Sx += w[k] * x[k];
    Sy += w[k] * y[k];
  }
  const double xm = Sx / S, ym = Sy / S;
  double Sxx = 0.0, Sxy = 0.0;
  for (std::size_t k = 0; k < n; ++k) {
    Sxx += w[k] * (x[k] - xm) * (x[k] - xm);
    Sxy += w[k] * (x[k] - xm) * (y[k] - ym);
  }
  LineFit f;
  f.slope = Sxy / Sxx;
  f.intercept = ym - f.slope * xm;
  double chi2 = 0.0;
  for (std::size_t k = 0; k < n; ++k) {
    const double e = y[k] - (f.intercept + f.slope * x[k]);
    f.residuals.push_back(e);
    chi2 += w[k] * e * e;
    const double one_minus_h = 1.0 - w[k] * (1.0 / S + (x[k] - xm) * (x[k] - xm) / Sxx);
    f.loo_residuals.push_back(one_minus_h > kMinOneMinusLeverage ? e / one_minus_h : kInf);
  }
  const double dof = static_cast<double>(n) - 2.0;
  double scale = 1.0;
  if (weighted) {
    if (dof > 0.0 && chi2 > dof + 3.0 * std::sqrt(2.0 * dof)) scale = chi2 / dof;
  } else {
    scale = dof > 0.0 ? chi2 / dof : kInf;
  }
  f.slope_sigma = std::sqrt(scale / Sxx);
  f.intercept_sigma = std::sqrt(scale * (1.0 / S + xm * xm / Sxx));
  return f;
}

double rms(double sum_of_squares, double count) {
  return count > 0.0 ? std::sqrt(sum_of_squares / count) : 0.0;
}

// The recipe check and the fit refuse the same designs (design.hpp).
void require_design(Model model, const std::vector<Observation>& observations) {
  std::vector<DesignPoint> points;
  for (const Observation& o : observations) points.push_back({o.role, o.applied_nT});
  if (const auto why = design_shortfall(model, points))
    throw CalibError(std::string(to_string(model)) + ": " + *why);
}

FitResult fit_paper(Model model, const std::vector<Observation>& observations) {
  require_design(model, observations);
  const ZeroField z = zero_field(observations);
  // Single-axis fit steps per excitation axis j: B_j ≠ 0 and the other two exactly 0.
  std::array<std::vector<const Observation*>, 3> sweeps;
  for (const Observation& o : observations) {
    if (o.role != Role::fit) continue;
    require_usable(o);
    for (int j = 0; j < 3; ++j) {
      const int j1 = (j + 1) % 3, j2 = (j + 2) % 3;
      if (o.applied_nT(j) != 0.0 && o.applied_nT(j1) == 0.0 && o.applied_nT(j2) == 0.0) {
        sweeps[j].push_back(&o);
      }
    }
  }
  bool weighted = true;
  for (int j = 0; j < 3; ++j) weighted = weighted && all_sems_positive(sweeps[j]);

  Mat3 A, b_ij, A_sigma, intercept_sigma, residual_rms;
  Vec3 ss_axis = Vec3::Zero();
  double ss_loo = 0.0, n_loo = 0.0, n_sweep = 0.0;
  for (int j = 0; j < 3; ++j) {
    const auto& steps = sweeps[j];
    std::vector<double> x;
    for (const Observation* o : steps) x.push_back(o->applied_nT(j));
    n_sweep += static_cast<double>(steps.size());
    for (int i = 0; i < 3; ++i) {
      std::vector<double> y, w;
      for (const Observation* o : steps) {
        y.push_back(o->stats.mean_nT(i) - z.B0_nT(i));
        w.push_back(weighted ? 1.0 / (o->stats.sem_nT(i) * o->stats.sem_nT(i)) : 1.0);
      }
      const LineFit f = fit_line(x, y, w, weighted);
      A(i, j) = f.slope;
      b_ij(i, j) = f.intercept;
      A_sigma(i, j) = f.slope_sigma;
      intercept_sigma(i, j) = f.intercept_sigma;
      double ss = 0.0;
      for (double e : f.residuals) ss += e * e;
      residual_rms(i, j) = rms(ss, static_cast<double>(steps.size()));
      ss_axis(i) += ss;
      for (double e : f.loo_residuals) ss_loo += e * e;
      n_loo += static_cast<double>(f.loo_residuals.size());
    }
  }

  FitResult r{Calibration::from_b_ij(model, z.B0_nT, b_ij, A)};
  // Uncertainty of b: the sweeps run in one power session whose offset differs from the
  // mean of the zero-field sessions by a draw with the session spread s, and the intercept
  // also carries B0's error, so σ(b_ij)² = σ_intercept² + s² + σ(B0)² = σ_intercept² +
  // s²(1 + 1/n_sessions). That offset is common to all three j, so it enters b_i = Σ_j b_ij
  // with weight 3: σ(b_i)² = Σ_j σ_intercept,ij² + 9(s² + σ(B0)²). This is why b's
  // uncertainty is dominated by session repeatability. With one session s is unknown and
  // only σ(B0) (that session's sem) enters. s also holds each session mean's own noise
  // (σ²/N_session), which makes the term conservative by that much: ~0.02 nT² of ~10 nT²
  // for the paper's 1200 samples per session.
  const Vec3 common_var = z.spread_sd_nT.cwiseAbs2() + z.B0_sigma_nT.cwiseAbs2();
  for (int i = 0; i < 3; ++i) {
    for (int j = 0; j < 3; ++j) {
      r.b_ij_sigma_nT(i, j) =
          std::sqrt(intercept_sigma(i, j) * intercept_sigma(i, j) + common_var(i));
    }
    r.b_sigma_nT(i) = std::sqrt(intercept_sigma.row(i).cwiseAbs2().sum() + 9.0 * common_var(i));
  }
  r.B0_sigma_nT = z.B0_sigma_nT;
  r.A_sigma = A_sigma;
  r.session_means_nT = z.session_means_nT;
  r.session_spread_sd_nT = z.spread_sd_nT;
  r.residual_rms_nT = residual_rms;
  for (int i = 0; i < 3; ++i) r.residual_rms_axis_nT(i) = rms(ss_axis(i), n_sweep);
  r.loo_cv_rms_nT = rms(ss_loo, n_loo);
  r.n_steps_used = z.n_steps + static_cast<std::size_t>(n_sweep);
  return r;
}

// W = o + M·B over every non-zero fit step (docs/calibration.md, beyond the paper). Zero-field
// steps are not used: the paper finds the field-on offset differs from B0 (its b), so o is
// the offset of the field-on steps alone. Each output axis is its own 4-parameter linear
// LS problem on the same design [1, B]; the axes' noises are independent, so the 12×12
// covariance is block-diagonal.
FitResult fit_affine(const std::vector<Observation>& observations) {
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
    X.block<1, 3>(k, 1) = steps[k]->applied_nT.transpose();
  }
  Eigen::Vector4d col_scale = Eigen::Vector4d::Ones();
  for (int c = 1; c < p; ++c) {
    const double m = X.col(c).cwiseAbs().maxCoeff();
    col_scale(c) = m > 0.0 ? 1.0 / m : 1.0;
  }
  const Eigen::MatrixXd Xs = X * col_scale.asDiagonal();
  require_design(Model::affine, observations);
  const bool weighted = all_sems_positive(steps);

  Vec3 offset, rss_axis = Vec3::Zero(), sigma_o;
  Mat3 M, sigma_M;
  Eigen::Matrix<double, kAffineParameters, kAffineParameters> cov;
  cov.setZero();
  double ss_loo = 0.0;
  const double dof = static_cast<double>(n - p);
  for (int i = 0; i < 3; ++i) {
    Eigen::VectorXd w(n), y(n);
    for (Eigen::Index k = 0; k < n; ++k) {
      const double sem = steps[k]->stats.sem_nT(i);
      w(k) = weighted ? 1.0 / (sem * sem) : 1.0;
      y(k) = steps[k]->stats.mean_nT(i);
    }
    const Eigen::MatrixXd G = Xs.transpose() * w.asDiagonal() * Xs;
    const Eigen::Matrix4d Cs = G.ldlt().solve(Eigen::Matrix4d::Identity());
    const Eigen::Vector4d theta_s = Cs * (Xs.transpose() * w.asDiagonal() * y);
    const Eigen::Vector4d theta = col_scale.asDiagonal() * theta_s;
    const Eigen::VectorXd e = y - Xs * theta_s;
    const double chi2 = (w.array() * e.array().square()).sum();
    rss_axis(i) = e.squaredNorm();
    // Leave-one-out residual e_k/(1 − h_kk), exact for linear least squares.
    for (Eigen::Index k = 0; k < n; ++k) {
      const double h = w(k) * (Xs.row(k) * Cs * Xs.row(k).transpose()).value();
      const double loo = 1.0 - h > kMinOneMinusLeverage ? e(k) / (1.0 - h) : kInf;
      ss_loo += loo * loo;
    }
    // docs/calibration.md: covariance σ̂²(XᵀX)⁻¹, σ̂² = RSS/(n − p) (weighted: χ²/(n − p) with
    // (XᵀWX)⁻¹). Always scaled: pooled single- and multi-axis steps see the paper's
    // b switching on per axis, a misfit the sems cannot show. With n = p: exact sems
    // weighted, unknown (+inf) unweighted.
    const double scale = dof > 0.0 ? chi2 / dof : (weighted ? 1.0 : kInf);
    Eigen::Matrix4d C = col_scale.asDiagonal() * Cs * col_scale.asDiagonal();
    // inf·0 would be NaN: an unknown scale leaves exact zeros at zero.
    C = C.unaryExpr([scale](double c) { return c == 0.0 ? 0.0 : scale * c; });
    offset(i) = theta(0);
    M.row(i) = theta.tail<3>().transpose();
    sigma_o(i) = std::sqrt(C(0, 0));
    for (int c = 0; c < 3; ++c) sigma_M(i, c) = std::sqrt(C(1 + c, 1 + c));
    // Parameter index of o_i is i, of M_ic is 3 + 3i + c.
    const std::array<int, p> idx = {i, 3 + 3 * i, 4 + 3 * i, 5 + 3 * i};
    for (int a = 0; a < p; ++a) {
      for (int b = 0; b < p; ++b) cov(idx[a], idx[b]) = C(a, b);
    }
  }

  FitResult r{Calibration::affine(offset, M)};
  r.B0_sigma_nT = sigma_o;
  r.A_sigma = sigma_M;
  r.covariance = cov;
  const ZeroField z = zero_field(observations);  // reported beside the fit, not used by it
  r.session_means_nT = z.session_means_nT;
  r.session_spread_sd_nT = z.spread_sd_nT;
  for (int i = 0; i < 3; ++i) r.residual_rms_axis_nT(i) = rms(rss_axis(i), static_cast<double>(n));
  r.loo_cv_rms_nT = rms(ss_loo, 3.0 * static_cast<double>(n));
  r.n_steps_used = steps.size();
  return r;
}

}  // namespace

const char* to_string(Role role) {
  switch (role) {
    case Role::zero_field:
      return "zero_field";
    case Role::fit:
      return "fit";
    case Role::check:
      return "check";
    case Role::validation:
      return "validation";
  }
  return "unknown";
}

std::optional<Role> role_from_string(std::string_view name) {
  for (Role r : {Role::zero_field, Role::fit, Role::check, Role::validation})
    if (name == to_string(r)) return r;
  return std::nullopt;
}

FitResult fit(Model model, const std::vector<Observation>& observations) {
  return model == Model::affine ? fit_affine(observations) : fit_paper(model, observations);
}

}  // namespace hb::calib
