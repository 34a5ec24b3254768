// The 12-parameter affine model W = o + M·B (docs/calibration.md, beyond the paper).
#include <cmath>
#include <random>

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include "hb/calib/fit.hpp"
#include "hb/calib/paper_data.hpp"
#include "monte_carlo.hpp"
#include "synthetic.hpp"

namespace hb::calib {
namespace {

const Vec3 kOffset(-310.0, 95.0, 1210.0);
const Mat3 kM = (Mat3() << 0.982, 0.024, -0.011,  //
                 -0.035, 1.013, 0.007,            //
                 0.019, -0.028, 0.994)
                    .finished();

// Single-axis sweeps plus the Table-1 vectors as fit steps, and one zero-field dwell far
// from o (the fit must leave it out).
std::vector<Observation> affine_run(std::mt19937_64* rng, double step_sigma_nT) {
  std::normal_distribution<double> gauss(0.0, 1.0);
  std::vector<Vec3> fields;
  for (int j = 0; j < 3; ++j) {
    for (double level : testing::paper_levels()) {
      Vec3 B = Vec3::Zero();
      B(j) = level;
      fields.push_back(B);
    }
  }
  for (const PaperTable1Row& r : paper_table1()) fields.push_back(r.true_nT);
  std::vector<Observation> obs;
  obs.push_back(
      {Role::zero_field, Vec3::Zero(), testing::stats_of(Vec3(1e5, 1e5, 1e5), 1, 100), 0});
  for (const Vec3& B : fields) {
    Vec3 W = kOffset + kM * B;
    if (rng) W += step_sigma_nT * Vec3(Vec3::NullaryExpr([&] { return gauss(*rng); }));
    Observation o;
    o.applied_nT = B;
    o.stats = testing::stats_of(W, rng ? step_sigma_nT * 10.0 : 0.0, 100);
    obs.push_back(o);
  }
  return obs;
}

constexpr std::size_t kFitSteps = 30 + kPaperTable1Rows;

TEST(FitAffine, NoiseFreeRecoversOffsetAndMatrix) {
  const FitResult r = fit(Model::affine, affine_run(nullptr, 0.0));
  EXPECT_EQ(r.calibration.model(), Model::affine);
  EXPECT_LE((r.calibration.B0_nT() - kOffset).cwiseAbs().maxCoeff(), 1e-9);
  EXPECT_LE((r.calibration.A() - kM).cwiseAbs().maxCoeff(), 1e-12);
  EXPECT_EQ(r.calibration.b_nT(), Vec3::Zero());
  EXPECT_EQ(r.n_steps_used, kFitSteps);  // zero-field dwell not used
  EXPECT_EQ(r.session_means_nT.size(), 1u);
  ASSERT_TRUE(r.covariance.has_value());
  EXPECT_TRUE(r.covariance->allFinite());
}

TEST(FitAffine, OnPaperModelDataWithAllAxesOnGivesEq11) {
  // For fields on all three axes eq. 6 is affine with o = B0 + b (eq. 11).
  const testing::Truth t;
  std::vector<Observation> obs;
  for (const PaperTable1Row& r : paper_table1()) {
    obs.push_back({Role::fit, r.true_nT, testing::stats_of(t.W(r.true_nT), 0.0, 10), -1});
  }
  const FitResult r = fit(Model::affine, obs);
  EXPECT_LE((r.calibration.B0_nT() - (t.B0_nT + t.b_ij_nT.rowwise().sum())).norm(), 1e-8);
  EXPECT_LE((r.calibration.A() - t.A).cwiseAbs().maxCoeff(), 1e-12);
}

TEST(FitAffine, NoisyRecoveryWithinReportedSigmaAndLooAboveResidual) {
  std::mt19937_64 rng(42);
  const double sigma_m = 0.5;  // 5 nT per sample, 100 samples
  const FitResult r = fit(Model::affine, affine_run(&rng, sigma_m));
  const auto& cov = *r.covariance;
  for (int i = 0; i < 3; ++i) {
    EXPECT_NEAR(cov(i, i), r.B0_sigma_nT(i) * r.B0_sigma_nT(i), 1e-12);
    EXPECT_LE(std::abs(r.calibration.B0_nT()(i) - kOffset(i)), testing::kSigmas * r.B0_sigma_nT(i));
    for (int c = 0; c < 3; ++c) {
      EXPECT_NEAR(cov(3 + 3 * i + c, 3 + 3 * i + c), r.A_sigma(i, c) * r.A_sigma(i, c), 1e-18);
      EXPECT_LE(std::abs(r.calibration.A()(i, c) - kM(i, c)), testing::kSigmas * r.A_sigma(i, c));
    }
  }
  EXPECT_TRUE(cov.isApprox(cov.transpose()));
  // Residual RMS of n = 44 steps estimates σ_m with relative sd ≈ 1/√(2(n − 4)) = 0.11.
  for (int i = 0; i < 3; ++i) EXPECT_NEAR(r.residual_rms_axis_nT(i), sigma_m, 0.5 * sigma_m);
  // Leave-one-out errors e/(1 − h) are never smaller than the residuals e.
  const double rms_all = std::sqrt(r.residual_rms_axis_nT.squaredNorm() / 3.0);
  EXPECT_TRUE(std::isfinite(r.loo_cv_rms_nT));
  EXPECT_GE(r.loo_cv_rms_nT, rms_all);
  EXPECT_LE(r.loo_cv_rms_nT, 1.5 * rms_all);  // 44 steps, 4 parameters: mean h = 0.09
  EXPECT_LT(r.calibration.cond_A(), 1.2);
}

TEST(FitAffine, MonteCarloReportedSigmaMatchesSpread) {
  constexpr std::size_t kTrials = 500;
  std::mt19937_64 rng(7);
  testing::Tally o[3], m[3][3];
  for (std::size_t k = 0; k < kTrials; ++k) {
    const FitResult r = fit(Model::affine, affine_run(&rng, 0.5));
    for (int i = 0; i < 3; ++i) {
      o[i].add(r.calibration.B0_nT()(i) - kOffset(i), r.B0_sigma_nT(i));
      for (int c = 0; c < 3; ++c) m[i][c].add(r.calibration.A()(i, c) - kM(i, c), r.A_sigma(i, c));
    }
  }
  // σ̂² = RSS/(n − p) has relative variance 2/(n − p).
  const double tol = testing::ratio_tolerance(kTrials, 2.0 / (kFitSteps - 4.0));
  for (int i = 0; i < 3; ++i) {
    EXPECT_NEAR(o[i].sd() / o[i].rms_reported(), 1.0, tol);
    for (int c = 0; c < 3; ++c) EXPECT_NEAR(m[i][c].sd() / m[i][c].rms_reported(), 1.0, tol);
  }
}

TEST(FitAffine, CoplanarOrTooFewStepsAreRefused) {
  std::vector<Observation> obs = affine_run(nullptr, 0.0);
  std::vector<Observation> xy;
  for (const Observation& o : obs) {
    if (o.applied_nT.z() == 0.0) xy.push_back(o);  // every point in the plane B_z = 0
  }
  EXPECT_THAT([&] { fit(Model::affine, xy); },
              ::testing::ThrowsMessage<CalibError>(::testing::HasSubstr("affine")));
  // Four points on the plane B_x + B_y + B_z = 3000: rank 3 once the constant is included.
  std::vector<Observation> tilted;
  for (const Vec3& B :
       {Vec3(1000, 1000, 1000), Vec3(3000, 0, 0), Vec3(0, 3000, 0), Vec3(500, 500, 2000)}) {
    tilted.push_back({Role::fit, B, testing::stats_of(kOffset + kM * B, 0.0, 10), -1});
  }
  EXPECT_THROW(fit(Model::affine, tilted), CalibError);
  tilted.pop_back();
  EXPECT_THROW(fit(Model::affine, tilted), CalibError);
}

TEST(FitAffine, FourUnweightedPointsFitExactlyWithUnknownSigmaNotNaN) {
  std::vector<Observation> obs;
  for (const Vec3& B :
       {Vec3(1000, 0, 0), Vec3(0, 2000, 0), Vec3(0, 0, 3000), Vec3(1000, 1000, 1000)}) {
    obs.push_back({Role::fit, B, testing::stats_of(kOffset + kM * B, 0.0, 1), -1});
  }
  const FitResult r = fit(Model::affine, obs);
  EXPECT_LE((r.calibration.A() - kM).cwiseAbs().maxCoeff(), 1e-12);
  EXPECT_FALSE(r.covariance->hasNaN());
  EXPECT_TRUE(std::isinf(r.A_sigma(0, 0)));
  EXPECT_TRUE(std::isinf(r.loo_cv_rms_nT));  // each point alone fixes the fit
}

}  // namespace
}  // namespace hb::calib
