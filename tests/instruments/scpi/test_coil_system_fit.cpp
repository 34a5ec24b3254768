// The coil-system calibration: the least-squares fit of K and B_ambient, and the sweep that
// measures it with the reference magnetometer, against the simulated cage's hidden truth.
#include "hb/cage/coil_system_fit.hpp"

#include <gtest/gtest.h>

#include <cmath>

#include "hb/sim/supply_cage.hpp"

namespace hb::cage {
namespace {

const Mat3 kK{{{61000.0, 900.0, -500.0}, {-350.0, 59500.0, 700.0}, {250.0, -800.0, 60500.0}}};
const Vec3 kAmbient{17000.0, -2500.0, 42000.0};

Vec3 field(const Vec3& i) {
  Vec3 b = kAmbient;
  for (std::size_t r = 0; r < 3; ++r)
    for (std::size_t c = 0; c < 3; ++c) b[r] += kK[r][c] * i[c];
  return b;
}

TEST(CoilSystemFit, NoiselessPointsGiveTheTruthBack) {
  std::vector<CoilSystemPoint> points;
  for (std::size_t axis = 0; axis < 3; ++axis) {
    for (double a : {-1.0, -0.3, 0.4, 1.0}) {
      Vec3 i{};
      i[axis] = a;
      points.push_back({i, field(i)});
    }
  }
  const auto fit = fit_coil_system(points);
  for (std::size_t r = 0; r < 3; ++r) {
    for (std::size_t c = 0; c < 3; ++c)
      EXPECT_NEAR(fit.calibration.coil_matrix_nT_per_A[r][c], kK[r][c], 1e-6);
    EXPECT_NEAR(fit.calibration.ambient_nT[r], kAmbient[r], 1e-6);
    EXPECT_LT(fit.rms_residual_nT[r], 1e-6);
  }
}

TEST(CoilSystemFit, ASweepOfOneAxisCannotDetermineTheOthers) {
  std::vector<CoilSystemPoint> points;
  for (double a : {-1.0, -0.5, 0.0, 0.5, 1.0, 0.8})
    points.push_back({{a, 0.0, 0.0}, field({a, 0, 0})});
  EXPECT_THROW(fit_coil_system(points), std::invalid_argument);
  EXPECT_THROW(fit_coil_system({points.begin(), points.begin() + 3}), std::invalid_argument);
}

TEST(CoilSystemFit, TheSweepRecoversTheSimulatedCagesTruthWithinItsUncertainty) {
  auto clock = instruments::make_virtual_clock();
  sim::SimConfig config;
  config.cage.coil_matrix_nT_per_A = kK;
  config.cage.ambient_nT = kAmbient;
  config.reference.noise_nT = 2.0;
  sim::SimCage world(config, *clock);
  std::array<std::unique_ptr<instruments::CurrentSupply>, 3> supplies;
  for (std::size_t i = 0; i < 3; ++i)
    supplies[i] = std::make_unique<sim::SimSupply>(world.supply(i));
  // The controller knows nothing yet: an identity placeholder, unused by the sweep.
  const CageCalibration placeholder{{{{1.0, 0.0, 0.0}, {0.0, 1.0, 0.0}, {0.0, 0.0, 1.0}}}, {}};
  SupplyCage cage(std::move(supplies), placeholder, {}, *clock);
  sim::SimReferenceMagnetometer reference(world);
  CoilSystemSweep sweep;
  sweep.max_current_A = 1.5;
  sweep.levels = 21;
  sweep.samples = 4;
  const auto points = sweep_coil_system(cage, reference, *clock, sweep);
  ASSERT_EQ(points.size(), 63u);
  for (std::size_t i = 0; i < 3; ++i) EXPECT_FALSE(world.supply(i).output()) << "safe at the end";
  const auto fit = fit_coil_system(points);
  for (std::size_t r = 0; r < 3; ++r) {
    for (std::size_t c = 0; c < 3; ++c) {
      const double sigma = fit.coil_matrix_sigma_nT_per_A[r][c];
      EXPECT_GT(sigma, 0.0);
      EXPECT_NEAR(fit.calibration.coil_matrix_nT_per_A[r][c], kK[r][c], 5.0 * sigma) << r << c;
    }
    EXPECT_NEAR(fit.calibration.ambient_nT[r], kAmbient[r], 5.0 * fit.ambient_sigma_nT[r]) << r;
    // The residual is the reference noise averaged over the samples of a level: 2 / √4 nT.
    EXPECT_NEAR(fit.rms_residual_nT[r], 2.0 / std::sqrt(4.0), 0.4) << r;
  }
  // The σ are what the noise allows: the slope of 21 levels over ±1.5 A with 1 nT per level.
  double sxx = 0.0;
  for (std::size_t k = 0; k < 21; ++k) sxx += std::pow(1.5 * (-1.0 + 2.0 * k / 20.0), 2);
  EXPECT_NEAR(fit.coil_matrix_sigma_nT_per_A[0][0], 1.0 / std::sqrt(sxx), 0.4 / std::sqrt(sxx));
}

}  // namespace
}  // namespace hb::cage
