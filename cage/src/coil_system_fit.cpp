#include "hb/cage/coil_system_fit.hpp"

#include <Eigen/Dense>
#include <cmath>
#include <stdexcept>
#include <utility>

namespace hb::cage {

CoilSystemFit fit_coil_system(const std::vector<CoilSystemPoint>& points) {
  constexpr Eigen::Index kParams = 4;  // three currents and the constant
  const auto n = static_cast<Eigen::Index>(points.size());
  if (n <= kParams)
    throw std::invalid_argument("a coil-system fit needs more than 4 points, got " +
                                std::to_string(points.size()));
  Eigen::MatrixXd x(n, kParams);
  Eigen::MatrixXd b(n, 3);
  for (Eigen::Index r = 0; r < n; ++r) {
    const auto& p = points[static_cast<std::size_t>(r)];
    x.row(r) << p.current_A[0], p.current_A[1], p.current_A[2], 1.0;
    b.row(r) << p.field_nT[0], p.field_nT[1], p.field_nT[2];
  }
  // Column-pivoting QR: the rank says whether the sweep spans every axis.
  const Eigen::ColPivHouseholderQR<Eigen::MatrixXd> qr(x);
  if (qr.rank() < kParams)
    throw std::invalid_argument(
        "the currents do not determine K and the ambient field: every axis needs at least two "
        "distinct currents");
  const Eigen::MatrixXd coef = qr.solve(b);  // 4×3: column i is row i of [K | a]
  const Eigen::MatrixXd xtx_inv = (x.transpose() * x).inverse();
  CoilSystemFit fit;
  fit.points = points.size();
  for (std::size_t i = 0; i < 3; ++i) {
    const auto col = static_cast<Eigen::Index>(i);
    const Eigen::VectorXd residual = b.col(col) - x * coef.col(col);
    const double rss = residual.squaredNorm();
    fit.rms_residual_nT[i] = std::sqrt(rss / static_cast<double>(n));
    const double variance = rss / static_cast<double>(n - kParams);
    for (std::size_t j = 0; j < 3; ++j) {
      const auto k = static_cast<Eigen::Index>(j);
      fit.calibration.coil_matrix_nT_per_A[i][j] = coef(k, col);
      fit.coil_matrix_sigma_nT_per_A[i][j] = std::sqrt(variance * xtx_inv(k, k));
    }
    fit.calibration.ambient_nT[i] = coef(3, col);
    fit.ambient_sigma_nT[i] = std::sqrt(variance * xtx_inv(3, 3));
  }
  return fit;
}

namespace {

CoilSystemPoint measure(SupplyCage& cage, instruments::ReferenceMagnetometer& reference,
                        instruments::Clock& clock, const CoilSystemSweep& sweep) {
  clock.sleep_for(sweep.settle_s);
  CoilSystemPoint p;
  p.samples = sweep.samples;
  const double n = static_cast<double>(sweep.samples);
  std::vector<std::pair<Vec3, Vec3>> readings;  // field, current
  for (std::size_t s = 0; s < sweep.samples; ++s)
    readings.emplace_back(reference.read_field_nT(), cage.read_current_A());
  for (const auto& [b, i] : readings)
    for (std::size_t a = 0; a < 3; ++a) {
      p.field_nT[a] += b[a] / n;
      p.current_A[a] += i[a] / n;
    }
  // Two passes: the spread is small beside the mean (0.2 nT in 90 000 nT).
  if (sweep.samples > 1) {
    for (const auto& [b, i] : readings)
      for (std::size_t a = 0; a < 3; ++a) {
        p.field_sd_nT[a] += (b[a] - p.field_nT[a]) * (b[a] - p.field_nT[a]) / (n - 1);
        p.current_sd_A[a] += (i[a] - p.current_A[a]) * (i[a] - p.current_A[a]) / (n - 1);
      }
    for (std::size_t a = 0; a < 3; ++a) {
      p.field_sd_nT[a] = std::sqrt(p.field_sd_nT[a]);
      p.current_sd_A[a] = std::sqrt(p.current_sd_A[a]);
    }
  }
  return p;
}

}  // namespace

std::vector<CoilSystemPoint> sweep_coil_system(SupplyCage& cage,
                                               instruments::ReferenceMagnetometer& reference,
                                               instruments::Clock& clock,
                                               const CoilSystemSweep& sweep) {
  if (sweep.levels < 2 || sweep.samples < 1)
    throw std::invalid_argument("a coil-system sweep needs at least 2 levels and 1 sample");
  if (!(sweep.max_current_A > 0.0) || sweep.max_current_A > cage.limits().current_limit_A)
    throw std::invalid_argument("sweep current " + std::to_string(sweep.max_current_A) +
                                " A must be > 0 and within the cage's limit " +
                                std::to_string(cage.limits().current_limit_A) + " A");
  std::vector<CoilSystemPoint> points;
  try {
    cage.set_currents_A({0.0, 0.0, 0.0});
    cage.set_output(true);
    for (std::size_t axis = 0; axis < 3; ++axis) {
      for (std::size_t k = 0; k < sweep.levels; ++k) {
        Vec3 current{};
        current[axis] = sweep.max_current_A * (-1.0 + 2.0 * static_cast<double>(k) /
                                                          static_cast<double>(sweep.levels - 1));
        cage.set_currents_A(current);
        points.push_back(measure(cage, reference, clock, sweep));
        points.back().axis = axis;
        points.back().set_A = current[axis];
      }
      cage.set_currents_A({0.0, 0.0, 0.0});
    }
  } catch (const instruments::InstrumentError&) {
    cage.safe_state();
    throw;
  }
  cage.safe_state();
  return points;
}

}  // namespace hb::cage
