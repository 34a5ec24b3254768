#include <cmath>
#include <limits>

#include <gtest/gtest.h>

#include "hb/calib/validation.hpp"

namespace hb::calib {
namespace {

// Identity correction, so every error below is exactly the offset put into the reading.
const Calibration kIdentity = Calibration::affine(Vec3::Zero(), Mat3::Identity());

TEST(Validate, PassesAtTheLimitAndFailsJustBeyond) {
  const Vec3 B(1000, 2000, 3000);
  const ValidationResult at =
      validate(kIdentity, {{B, B + Vec3(50, -50, 0)}, {B, B + Vec3(0, 0, -50)}}, 50.0);
  EXPECT_TRUE(at.vectors[0].passed);
  EXPECT_TRUE(at.vectors[1].passed);
  EXPECT_TRUE(at.passed);
  EXPECT_DOUBLE_EQ(at.max_axis_error_nT, 50.0);
  EXPECT_DOUBLE_EQ(at.vectors[0].error_modulus_nT, std::sqrt(5000.0));
  EXPECT_EQ(at.vectors[0].error_nT, Vec3(50, -50, 0));
  EXPECT_EQ(at.vectors[0].corrected_nT, B + Vec3(50, -50, 0));

  const ValidationResult beyond =
      validate(kIdentity, {{B, B + Vec3(10, 0, 0)}, {B, B + Vec3(0, 50.001, 0)}}, 50.0);
  EXPECT_TRUE(beyond.vectors[0].passed);
  EXPECT_FALSE(beyond.vectors[1].passed);
  EXPECT_FALSE(beyond.passed);                          // one failing vector fails the run
  EXPECT_NEAR(beyond.max_axis_error_nT, 50.001, 1e-9);  // 2000 + 50.001 is not exact
  EXPECT_NEAR(beyond.max_modulus_nT, 50.001, 1e-9);
  EXPECT_NEAR(beyond.mean_modulus_nT, (10.0 + 50.001) / 2.0, 1e-9);
}

TEST(Validate, NoVectorIsNoPassAndBadLimitIsAnError) {
  const ValidationResult none = validate(kIdentity, {}, 50.0);
  EXPECT_FALSE(none.passed);
  EXPECT_EQ(none.mean_modulus_nT, 0.0);
  EXPECT_THROW(validate(kIdentity, {}, -1.0), CalibError);
  EXPECT_THROW(validate(kIdentity, {}, std::numeric_limits<double>::quiet_NaN()), CalibError);
}

}  // namespace
}  // namespace hb::calib
