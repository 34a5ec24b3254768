#include <cmath>
#include <limits>
#include <random>
#include <vector>

#include <gtest/gtest.h>

#include "hb/calib/step_stats.hpp"

namespace hb::calib {
namespace {

TEST(StepStats, HandComputedThreeSamples) {
  // x: 1, 3, 5 → mean 3, sd 2; y constant; z: 10, 0, −4 → mean 2, Σ(dev²) = 104, sd √52.
  const StepStats s = step_stats({{1, 2, 10}, {3, 2, 0}, {5, 2, -4}}, 3);
  EXPECT_EQ(s.n, 3u);
  EXPECT_EQ(s.n_invalid, 3u);
  EXPECT_DOUBLE_EQ(s.mean_nT.x(), 3.0);
  EXPECT_DOUBLE_EQ(s.mean_nT.y(), 2.0);
  EXPECT_DOUBLE_EQ(s.mean_nT.z(), 2.0);
  EXPECT_DOUBLE_EQ(s.sd_nT.x(), 2.0);
  EXPECT_DOUBLE_EQ(s.sd_nT.y(), 0.0);
  EXPECT_DOUBLE_EQ(s.sd_nT.z(), std::sqrt(52.0));
  EXPECT_DOUBLE_EQ(s.sem_nT.x(), 2.0 / std::sqrt(3.0));
  EXPECT_DOUBLE_EQ(s.sem_nT.z(), std::sqrt(52.0 / 3.0));
  EXPECT_EQ(s.min_nT, Vec3(1, 2, -4));
  EXPECT_EQ(s.max_nT, Vec3(5, 2, 10));
}

TEST(StepStats, LargeOffsetDoesNotCancel) {
  // 5 nT spread on a 60 000 nT field: the two-pass sd must still be exact to ~1e-9.
  const StepStats s = step_stats({{60000, 0, 0}, {60010, 0, 0}});
  EXPECT_NEAR(s.sd_nT.x(), std::sqrt(50.0), 1e-9);
}

TEST(StepStats, OneSampleHasNoSpreadAndNoneIsAnError) {
  const StepStats s = step_stats({{1, 2, 3}});
  EXPECT_EQ(s.sd_nT, Vec3::Zero());
  EXPECT_EQ(s.sem_nT, Vec3::Zero());
  EXPECT_THROW(step_stats({}, 5), CalibError);
  EXPECT_THROW(step_stats({{1, std::numeric_limits<double>::quiet_NaN(), 3}}), CalibError);
}

}  // namespace
}  // namespace hb::calib

namespace hb::calib {
namespace {

constexpr double kCount = 100000.0 / 15000.0;  // the HMR2300's 6.667 nT

TEST(Rounding, WithoutNoiseAMeanKeepsTheWholeRoundingAndNoiseRemovesIt) {
  EXPECT_NEAR(rounding_sigma_nT(kCount, 0.0), kCount / std::sqrt(12.0), 1e-12);
  // At σ = q/2 only the first harmonic is left: q·√(e^(−π²)/(2π²)) = 0.0016 q.
  constexpr double kPi = 3.14159265358979323846;
  EXPECT_NEAR(rounding_sigma_nT(kCount, kCount / 2.0),
              kCount * std::sqrt(std::exp(-kPi * kPi) / (2.0 * kPi * kPi)), 1e-9 * kCount);
  EXPECT_GT(rounding_sigma_nT(kCount, 0.1 * kCount), rounding_sigma_nT(kCount, 0.2 * kCount));
  EXPECT_EQ(rounding_sigma_nT(0.0, 1.0), 0.0);
  // Sheppard: well above a count, readings spread by σ² + q²/12.
  EXPECT_NEAR(rounded_spread_variance_nT2(kCount, 5.0), 25.0 + kCount * kCount / 12.0, 1e-6);
  EXPECT_EQ(rounded_spread_variance_nT2(kCount, 0.0), 0.0);
}

// Dwells of a sensor quieter than a count at fields spread over many counts: the error of each
// mean, over its claimed uncertainty, has an RMS of 1 once rounding is accounted for.
double rms_z(double sigma_nT, bool account, std::uint64_t seed) {
  std::mt19937_64 rng(seed);
  std::uniform_real_distribution<double> field(-3000.0, 3000.0);
  std::normal_distribution<double> noise(0.0, sigma_nT);
  constexpr int kDwells = 400;
  std::vector<StepStats> dwells;
  std::vector<double> truth;
  for (int d = 0; d < kDwells; ++d) {
    const double x = field(rng);
    std::vector<Vec3> readings;
    for (int k = 0; k < 100; ++k)
      readings.push_back(Vec3::Constant(kCount * std::round((x + noise(rng)) / kCount)));
    dwells.push_back(step_stats(readings));
    truth.push_back(x);
  }
  std::vector<StepStats*> all;
  for (auto& d : dwells) all.push_back(&d);
  if (account) account_for_rounding(all, kCount);
  double z2 = 0.0;
  for (int d = 0; d < kDwells; ++d) {
    const double sem = std::max(dwells[static_cast<std::size_t>(d)].sem_nT(0), 1e-9);
    z2 += std::pow(
        (dwells[static_cast<std::size_t>(d)].mean_nT(0) - truth[static_cast<std::size_t>(d)]) / sem,
        2);
  }
  return std::sqrt(z2 / kDwells);
}

TEST(Rounding, AQuietSensorsDwellMeansClaimTheUncertaintyTheyHave) {
  // 400 dwells: an RMS z of 1 within 4/√(2·400) = 0.14 (four standard deviations).
  const double tolerance = 4.0 / std::sqrt(2.0 * 400.0);
  for (const double sigma : {0.0, 0.5, 1.0, 2.0, 5.0}) {
    EXPECT_NEAR(rms_z(sigma, true, 11), 1.0, tolerance) << "noise " << sigma << " nT";
  }
  // Without it a dwell that reads one count throughout claims a sem of 0 (or near it).
  EXPECT_GT(rms_z(0.5, false, 11), 10.0);
}

}  // namespace
}  // namespace hb::calib
