#include <cmath>
#include <limits>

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
