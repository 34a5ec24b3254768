#include "hb/calib/design.hpp"

#include <algorithm>
#include <cmath>
#include <set>

#include <Eigen/QR>

namespace hb::calib {

namespace {

// Rank of the rows [1, Bx, By, Bz] over the non-zero fit fields, on columns scaled to unit
// maximum (nT and the constant 1 differ by orders of magnitude).
Eigen::Index affine_rank(const std::vector<DesignPoint>& points) {
  std::vector<Vec3> fields;
  for (const auto& p : points)
    if (p.role == Role::fit && !p.applied_nT.isZero(0.0)) fields.push_back(p.applied_nT);
  if (fields.empty()) return 0;
  Eigen::MatrixXd X(static_cast<Eigen::Index>(fields.size()), 4);
  for (Eigen::Index k = 0; k < X.rows(); ++k) {
    X(k, 0) = 1.0;
    X.block<1, 3>(k, 1) = fields[static_cast<std::size_t>(k)].transpose();
  }
  for (int c = 1; c < 4; ++c) {
    const double m = X.col(c).cwiseAbs().maxCoeff();
    if (m > 0.0) X.col(c) /= m;
  }
  Eigen::ColPivHouseholderQR<Eigen::MatrixXd> qr(X);
  qr.setThreshold(1e-9);
  return qr.rank();
}

}  // namespace

std::optional<std::string> design_shortfall(Model model, const std::vector<DesignPoint>& points) {
  if (model == Model::affine) {
    const auto r = affine_rank(points);
    if (r < 4)
      return "needs non-zero fit fields whose design [1, Bx, By, Bz] has rank 4 (found rank " +
             std::to_string(r) + ")";
    return std::nullopt;
  }
  const bool zero_field = std::any_of(points.begin(), points.end(),
                                      [](const auto& p) { return p.role == Role::zero_field; });
  if (!zero_field) return "needs a zero-field step";
  for (int axis = 0; axis < 3; ++axis) {
    std::set<double> levels;
    for (const auto& p : points) {
      const Vec3& f = p.applied_nT;
      const bool single_axis = f((axis + 1) % 3) == 0.0 && f((axis + 2) % 3) == 0.0;
      if (p.role == Role::fit && single_axis && f(axis) != 0.0) levels.insert(f(axis));
    }
    if (levels.size() < 2)
      return "needs at least 2 distinct non-zero single-axis levels on axis " +
             std::string(axis_name(axis)) + " (found " + std::to_string(levels.size()) + ")";
  }
  return std::nullopt;
}

Vec3 effective_sample_sigma_nT(double noise_sigma_nT, double quantum_nT, double coil_noise_sigma_nT,
                               const Mat3& A) {
  const double white = noise_sigma_nT * noise_sigma_nT + quantum_nT * quantum_nT / 12.0;
  // Independent coil noise on each axis reaches output i through row i of A.
  const Vec3 coil = coil_noise_sigma_nT * coil_noise_sigma_nT * A.cwiseAbs2().rowwise().sum();
  return (Vec3::Constant(white) + coil).cwiseSqrt();
}

PredictedSigmas predict_paper_sigmas(const PaperDesign& design) {
  const std::set<double> distinct(design.levels_nT.begin(), design.levels_nT.end());
  if (distinct.size() < 2 || distinct.count(0.0) != 0) {
    throw CalibError("design: needs at least 2 distinct non-zero levels");
  }
  if (design.samples_per_step == 0 || design.sessions == 0 || design.samples_per_session == 0) {
    throw CalibError("design: samples per step, sessions and samples per session must be > 0");
  }
  const double n = static_cast<double>(design.levels_nT.size());
  double xm = 0.0;
  for (double x : design.levels_nT) xm += x;
  xm /= n;
  double Sxx = 0.0;
  for (double x : design.levels_nT) Sxx += (x - xm) * (x - xm);
  const double sigma2 = design.sample_sigma_nT * design.sample_sigma_nT;
  const double sigma_m = std::sqrt(sigma2 / static_cast<double>(design.samples_per_step));
  const double slope = sigma_m / std::sqrt(Sxx);
  const double intercept = sigma_m * std::sqrt(1.0 / n + xm * xm / Sxx);
  // Variance of one zero-field session mean about B0: its power-up offset and its noise.
  const double ns = static_cast<double>(design.sessions);
  const double session_var = design.session_sigma_nT * design.session_sigma_nT +
                             sigma2 / static_cast<double>(design.samples_per_session);
  // Sweep session's offset (session_var) plus B0's error (session_var/ns), as in fit.cpp.
  const double common_var = session_var * (1.0 + 1.0 / ns);

  PredictedSigmas p;
  p.B0_nT = Vec3::Constant(std::sqrt(session_var / ns));
  p.A = Mat3::Constant(slope);
  p.b_ij_nT = Mat3::Constant(std::sqrt(intercept * intercept + common_var));
  p.b_nT = Vec3::Constant(std::sqrt(3.0 * intercept * intercept + 9.0 * common_var));
  return p;
}

}  // namespace hb::calib
