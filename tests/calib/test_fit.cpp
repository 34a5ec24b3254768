// The paper fit (eq. 1–10) on synthetic runs from a known, non-paper truth.
#include <cmath>

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include "hb/calib/fit.hpp"
#include "synthetic.hpp"

namespace hb::calib {
namespace {

using ::testing::HasSubstr;
using testing::make_run;
using testing::RunShape;
using testing::Truth;

bool all_finite(const FitResult& r) {
  return r.calibration.B0_nT().allFinite() && r.calibration.A().allFinite() &&
         r.calibration.b_nT().allFinite() && !r.B0_sigma_nT.hasNaN() && !r.b_sigma_nT.hasNaN() &&
         !r.b_ij_sigma_nT.hasNaN() && !r.A_sigma.hasNaN() && !r.residual_rms_nT.hasNaN() &&
         !r.residual_rms_axis_nT.hasNaN() && !std::isnan(r.loo_cv_rms_nT) &&
         !r.session_spread_sd_nT.hasNaN();
}

void expect_recovers(const FitResult& r, const Truth& t, double tol) {
  const Calibration& c = r.calibration;
  EXPECT_LE((c.B0_nT() - t.B0_nT).cwiseAbs().maxCoeff(), tol);
  ASSERT_TRUE(c.b_ij_nT().has_value());
  EXPECT_LE((*c.b_ij_nT() - t.b_ij_nT).cwiseAbs().maxCoeff(), tol);
  EXPECT_LE((c.b_nT() - t.b_ij_nT.rowwise().sum()).cwiseAbs().maxCoeff(), tol);
  EXPECT_LE((c.A() - t.A).cwiseAbs().maxCoeff(), tol);
}

RunShape noise_free_shape() {
  RunShape s;
  // Both polarities and a repeated level ("up-down" order): the fit must not assume
  // ascending positive levels.
  s.levels_nT = {-5000, -2500, 500, 1000, 2500, 5000, 2500};
  s.sessions = 3;
  return s;
}

TEST(FitPaper, NoiseFreeUnweightedRecoversTruth) {
  const Truth t;
  const auto obs = make_run(t, noise_free_shape(), nullptr);  // sem 0: unweighted
  for (Model m : {Model::paper, Model::paper_no_b}) {
    const FitResult r = fit(m, obs);
    EXPECT_EQ(r.calibration.model(), m);
    expect_recovers(r, t, 1e-9);
    EXPECT_TRUE(all_finite(r));
    EXPECT_EQ(r.n_steps_used, 3u + 3u * 7u);
    EXPECT_EQ(r.session_means_nT.size(), 3u);
    EXPECT_LE(r.residual_rms_axis_nT.maxCoeff(), 1e-9);
    EXPECT_LE(r.A_sigma.maxCoeff(), 1e-9);
  }
}

TEST(FitPaper, NoiseFreeWeightedRecoversTruth) {
  const Truth t;
  auto obs = make_run(t, noise_free_shape(), nullptr);
  // Positive sems switch on the 1/sem² weights; unequal ones so weighting matters.
  for (std::size_t k = 0; k < obs.size(); ++k) {
    obs[k].stats.sem_nT = Vec3(0.5, 0.7, 0.3) * (1.0 + 0.1 * static_cast<double>(k % 4));
  }
  const FitResult r = fit(Model::paper, obs);
  expect_recovers(r, t, 1e-9);
  EXPECT_TRUE(all_finite(r));
  // Exact data: σ come from the sems alone, and are positive.
  EXPECT_GT(r.A_sigma.minCoeff(), 0.0);
  EXPECT_GT(r.b_ij_sigma_nT.minCoeff(), 0.0);
}

TEST(FitPaper, SessionsAreGroupedAndAveraged) {
  auto stats = [](double x, std::size_t n) {
    return testing::stats_of(Vec3(x, 2 * x, -x), 1.0, n);
  };
  std::vector<Observation> obs = make_run(Truth{}, noise_free_shape(), nullptr);
  obs.erase(obs.begin(), obs.begin() + 3);  // replace the zero-field steps
  // Session 4 is two dwells (100 and 300 samples): one mean weighted by n,
  // (10·100 + 14·300)/400 = 13. The session-less dwell is a session of its own.
  obs.push_back({Role::zero_field, Vec3::Zero(), stats(10.0, 100), 4});
  obs.push_back({Role::zero_field, Vec3::Zero(), stats(14.0, 300), 4});
  obs.push_back({Role::zero_field, Vec3::Zero(), stats(15.0, 50), -1});
  obs.push_back({Role::validation, Vec3(1000, 1000, 1000), stats(1e6, 10), -1});  // unused
  const FitResult r = fit(Model::paper, obs);
  ASSERT_EQ(r.session_means_nT.size(), 2u);
  EXPECT_NEAR(r.session_means_nT[0].x(), 13.0, 1e-12);
  EXPECT_NEAR(r.session_means_nT[1].x(), 15.0, 1e-12);
  EXPECT_NEAR(r.calibration.B0_nT().x(), 14.0, 1e-12);
  EXPECT_NEAR(r.calibration.B0_nT().y(), 28.0, 1e-12);
  // Two means 2 apart: sd √2, σ(B0) = sd/√2 = 1.
  EXPECT_NEAR(r.session_spread_sd_nT.x(), std::sqrt(2.0), 1e-12);
  EXPECT_NEAR(r.B0_sigma_nT.x(), 1.0, 1e-12);
  EXPECT_NEAR(r.B0_sigma_nT.y(), 2.0, 1e-12);
}

TEST(FitPaper, OneLevelOnAnAxisIsRefusedNamingTheAxis) {
  RunShape s = noise_free_shape();
  s.levels_nT = {1000, 2000};
  std::vector<Observation> obs = make_run(Truth{}, s, nullptr);
  // Leave y with one level, measured twice.
  for (Observation& o : obs) {
    if (o.applied_nT.y() == 2000.0) o.applied_nT.y() = 1000.0;
  }
  try {
    fit(Model::paper, obs);
    FAIL() << "fit accepted one level on y";
  } catch (const CalibError& e) {
    EXPECT_THAT(e.what(), HasSubstr("axis y"));
    EXPECT_THAT(e.what(), HasSubstr("(found 1)"));
  }
  // Multi-axis steps do not count as levels of a single-axis sweep.
  for (Observation& o : obs) {
    if (o.applied_nT.y() != 0.0) o.applied_nT = Vec3(0, o.applied_nT.y(), 10.0);
  }
  EXPECT_THAT([&] { fit(Model::paper_no_b, obs); },
              ::testing::ThrowsMessage<CalibError>(HasSubstr("axis y")));
}

TEST(FitPaper, NoZeroFieldOrBadZeroFieldIsRefused) {
  std::vector<Observation> obs = make_run(Truth{}, noise_free_shape(), nullptr);
  std::vector<Observation> without(obs.begin() + 3, obs.end());
  EXPECT_THAT([&] { fit(Model::paper, without); },
              ::testing::ThrowsMessage<CalibError>(HasSubstr("zero-field")));
  obs[1].applied_nT = Vec3(0, 0, 5);
  EXPECT_THROW(fit(Model::paper, obs), CalibError);
  obs[1].applied_nT = Vec3::Zero();
  obs[1].stats.n = 0;
  EXPECT_THROW(fit(Model::paper, obs), CalibError);
}

TEST(FitPaper, TwoLevelsUnweightedGivesUnknownNotNaN) {
  // Two points per line and no sems: the line is exact, its σ unknowable (+inf), the
  // leave-one-out error undefined (+inf); nothing is NaN.
  RunShape s = noise_free_shape();
  s.levels_nT = {1000, 3000};
  const FitResult r = fit(Model::paper, make_run(Truth{}, s, nullptr));
  expect_recovers(r, Truth{}, 1e-9);
  EXPECT_TRUE(all_finite(r));
  EXPECT_TRUE(std::isinf(r.A_sigma(0, 0)));
  EXPECT_TRUE(std::isinf(r.loo_cv_rms_nT));
}

}  // namespace
}  // namespace hb::calib
