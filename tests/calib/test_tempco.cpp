// The temperature model's fit on plateaus made to a known line: the slopes come back exactly,
// their uncertainty is the propagation of the plateaus' own, and the model at a temperature
// is the line there.
#include <gtest/gtest.h>

#include <cmath>
#include <vector>

#include "hb/calib/tempco.hpp"

namespace hb::calib {
namespace {

const Mat3 kA = (Mat3() << 0.96, -0.02, 0.01, 0.002, 0.95, -0.004, 0.001, 0.056, 0.97).finished();
const Vec3 kB0(-600.0, 1300.0, -450.0);
const Vec3 kOffset(1.5, -2.0, 0.25);     // nT/°C
const Vec3 kScale(250.0, -180.0, 40.0);  // ppm/°C

PlateauCalibration plateau(double T_C, double B0_u = 1.5, double scale_u = 1e-5) {
  const double dT = T_C - kDefaultTRef_C;
  Mat3 A = kA;
  for (int i = 0; i < 3; ++i) A.row(i) *= 1.0 + kScale(i) * 1e-6 * dT;
  PlateauCalibration p;
  p.temperature_C = T_C;
  p.calibration = Calibration::from_b_ij(Model::paper, kB0 + kOffset * dT, Mat3::Constant(-3.0), A);
  p.B0_u_nT = Vec3::Constant(B0_u);
  p.B0_dof = Vec3::Constant(5.0);
  p.scale_u = Vec3::Constant(scale_u);
  return p;
}

TEST(Tempco, ALineThroughThePlateausIsFoundExactly) {
  const TempcoFit f = fit_tempco({plateau(-20), plateau(0), plateau(20), plateau(40), plateau(60)});
  for (int i = 0; i < 3; ++i) {
    EXPECT_NEAR(f.offset_nT_per_C(i), kOffset(i), 1e-9);
    EXPECT_NEAR(f.scale_ppm_per_C(i), kScale(i), 1e-6);
    EXPECT_NEAR(f.offset_chi2(i), 0.0, 1e-9);
  }
  EXPECT_EQ(f.min_C, -20.0);
  EXPECT_EQ(f.max_C, 60.0);
  EXPECT_EQ(f.plateaus, 5);
  EXPECT_TRUE(f.in_range(25.0));
  EXPECT_FALSE(f.in_range(61.0));
  // At T_ref the model is the truth at T_ref; elsewhere its line.
  EXPECT_NEAR((f.at_ref.A() - kA).cwiseAbs().maxCoeff(), 0.0, 1e-12);
  const Calibration at50 = f.at(50.0);
  EXPECT_NEAR((at50.B0_nT() - (kB0 + 30.0 * kOffset)).norm(), 0.0, 1e-9);
  EXPECT_NEAR(at50.A()(1, 1), kA(1, 1) * (1.0 - 180e-6 * 30.0), 1e-12);
}

// u(c) for equally uncertain plateaus is σ / √Sxx: 1.5 nT over √4000 °C for -20..60 step 20;
// five plateaus of 5 dof each give 5 × 5 = 25 dof when they weigh alike, and U = t(25)·u.
TEST(Tempco, TheSlopesUncertaintyIsThePlateausPropagated) {
  const TempcoFit f = fit_tempco({plateau(-20), plateau(0), plateau(20), plateau(40), plateau(60)});
  const double u = 1.5 / std::sqrt(4000.0);
  EXPECT_NEAR(f.offset_u(0), u, 1e-12);
  // Welch–Satterthwaite over the four plateaus away from the middle (its weight is 0):
  // (Σ a²)² / Σ a⁴/5 with a ∝ (±2, ±1): (4+1+1+4)² / ((16+1+1+16)/5) = 100·5/34.
  EXPECT_NEAR(f.offset_dof(0), 500.0 / 34.0, 1e-9);
  EXPECT_NEAR(f.offset_U(0), coverage_factor(500.0 / 34.0) * u, 1e-12);
  EXPECT_NEAR(f.scale_u_ppm(1), 1e-5 / std::sqrt(4000.0) / kA(1, 1) * 1e6, 1e-6);
}

TEST(Tempco, NeedsTwoPlateausAtDifferentTemperatures) {
  EXPECT_THROW(fit_tempco({plateau(20)}), CalibError);
  EXPECT_THROW(fit_tempco({plateau(20), plateau(20)}), CalibError);
}

}  // namespace
}  // namespace hb::calib
