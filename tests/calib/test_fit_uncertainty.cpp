// The paper fit's reported 1σ against Monte-Carlo spread and against the design formulas.
#include <random>

#include <gtest/gtest.h>

#include "hb/calib/design.hpp"
#include "hb/calib/fit.hpp"
#include "monte_carlo.hpp"
#include "synthetic.hpp"

namespace hb::calib {
namespace {

using testing::max_outside_3sigma;
using testing::ratio_tolerance;
using testing::Tally;

constexpr std::size_t kTrials = 1000;

PaperDesign paper_design() {
  PaperDesign d;
  d.levels_nT = testing::paper_levels();
  d.samples_per_step = 100;
  d.sample_sigma_nT = 5.0;
  d.sessions = 10;
  d.samples_per_session = 1200;
  d.session_sigma_nT = 3.0;
  return d;
}

testing::RunShape shape_of(const PaperDesign& d) {
  testing::RunShape s;
  s.levels_nT = d.levels_nT;
  s.samples_per_step = d.samples_per_step;
  s.sample_sigma_nT = d.sample_sigma_nT;
  s.sessions = d.sessions;
  s.samples_per_session = d.samples_per_session;
  s.session_sigma_nT = d.session_sigma_nT;
  return s;
}

// One zero-field session shared with the sweeps: every σ the fit reports is then exact
// (sems known, no session offset between B0 and the sweeps), so the 3σ interval must
// cover at the Gaussian 99.73%.
TEST(FitUncertainty, MonteCarloCoverageOfAAndBij) {
  const testing::Truth t;
  testing::RunShape shape = shape_of(paper_design());
  shape.sessions = 1;
  shape.sweeps_in_own_session = false;
  std::mt19937_64 rng(0x4a6f2011);
  Tally a[3][3], b[3][3];
  for (std::size_t trial = 0; trial < kTrials; ++trial) {
    const FitResult r = fit(Model::paper, testing::make_run(t, shape, &rng));
    for (int i = 0; i < 3; ++i) {
      for (int j = 0; j < 3; ++j) {
        a[i][j].add(r.calibration.A()(i, j) - t.A(i, j), r.A_sigma(i, j));
        b[i][j].add((*r.calibration.b_ij_nT())(i, j) - t.b_ij_nT(i, j), r.b_ij_sigma_nT(i, j));
      }
    }
  }
  const PredictedSigmas predicted = predict_paper_sigmas(paper_design());
  std::size_t a_out = 0, b_out = 0;
  for (int i = 0; i < 3; ++i) {
    for (int j = 0; j < 3; ++j) {
      for (const Tally* x : {&a[i][j], &b[i][j]}) {
        EXPECT_NEAR(x->sd() / x->rms_reported(), 1.0, ratio_tolerance(kTrials))
            << "(" << i << "," << j << ")";
        // Least squares is unbiased: the mean error is within 4σ/√M of 0.
        EXPECT_LE(std::abs(x->mean()), testing::kSigmas * x->rms_reported() / std::sqrt(kTrials));
      }
      // The slope's spread is what the design formula predicts (σ_m/√Sxx).
      EXPECT_NEAR(a[i][j].sd() / predicted.A(i, j), 1.0, ratio_tolerance(kTrials));
      a_out += a[i][j].outside_3sigma;
      b_out += b[i][j].outside_3sigma;
    }
  }
  EXPECT_LE(static_cast<double>(a_out), max_outside_3sigma(9 * kTrials));
  EXPECT_LE(static_cast<double>(b_out), max_outside_3sigma(9 * kTrials));
}

// The paper recipe: 10 zero-field power sessions, then the sweeps in a session of their
// own. b's σ is dominated by the session spread, estimated from 10 sessions, so the
// check is on √(mean σ̂²) against the empirical spread.
TEST(FitUncertainty, MonteCarloSessionTermOfB) {
  const testing::Truth t;
  const PaperDesign design = paper_design();
  const testing::RunShape shape = shape_of(design);
  std::mt19937_64 rng(0x5e55);
  Tally b0[3], b[3], bij[3][3];
  for (std::size_t trial = 0; trial < kTrials; ++trial) {
    const FitResult r = fit(Model::paper, testing::make_run(t, shape, &rng));
    for (int i = 0; i < 3; ++i) {
      b0[i].add(r.calibration.B0_nT()(i) - t.B0_nT(i), r.B0_sigma_nT(i));
      b[i].add(r.calibration.b_nT()(i) - t.b_ij_nT.row(i).sum(), r.b_sigma_nT(i));
      for (int j = 0; j < 3; ++j) {
        bij[i][j].add((*r.calibration.b_ij_nT())(i, j) - t.b_ij_nT(i, j), r.b_ij_sigma_nT(i, j));
      }
    }
  }
  // Each reported σ² is dominated by s², whose relative variance is 2/(n_sessions − 1).
  const double tol = ratio_tolerance(kTrials, 2.0 / (static_cast<double>(design.sessions) - 1));
  for (int i = 0; i < 3; ++i) {
    EXPECT_NEAR(b0[i].sd() / b0[i].rms_reported(), 1.0, tol) << "B0 " << i;
    EXPECT_NEAR(b[i].sd() / b[i].rms_reported(), 1.0, tol) << "b " << i;
    for (int j = 0; j < 3; ++j) {
      EXPECT_NEAR(bij[i][j].sd() / bij[i][j].rms_reported(), 1.0, tol) << i << "," << j;
    }
  }
}

// With a spread across sessions exactly the design's and exact sems, the fit's σ are the
// design formulas to rounding.
TEST(FitUncertainty, PredictedSigmasEqualReportedForThePaperDesign) {
  const PaperDesign d = paper_design();
  const testing::Truth t;
  testing::RunShape shape = shape_of(d);
  shape.session_sigma_nT = 0.0;
  std::vector<Observation> obs = testing::make_run(t, shape, nullptr);
  const double session_var =
      d.session_sigma_nT * d.session_sigma_nT + d.sample_sigma_nT * d.sample_sigma_nT / 1200.0;
  // ±c alternating over 10 sessions: sample variance 10c²/9 = session_var.
  const double c = std::sqrt(session_var * 0.9);
  const double sem = d.sample_sigma_nT / std::sqrt(static_cast<double>(d.samples_per_step));
  int sign = 1;
  for (Observation& o : obs) {
    if (o.role == Role::zero_field) {
      o.stats.mean_nT += Vec3::Constant(sign * c);
      sign = -sign;
    } else {
      o.stats.sem_nT = Vec3::Constant(sem);
    }
  }
  const FitResult r = fit(Model::paper, obs);
  const PredictedSigmas p = predict_paper_sigmas(d);
  constexpr double kRel = 1e-9;
  EXPECT_LE(((r.A_sigma - p.A).array() / p.A.array()).abs().maxCoeff(), kRel);
  EXPECT_LE(((r.b_ij_sigma_nT - p.b_ij_nT).array() / p.b_ij_nT.array()).abs().maxCoeff(), kRel);
  EXPECT_LE(((r.b_sigma_nT - p.b_nT).array() / p.b_nT.array()).abs().maxCoeff(), kRel);
  EXPECT_LE(((r.B0_sigma_nT - p.B0_nT).array() / p.B0_nT.array()).abs().maxCoeff(), kRel);
  // docs/calibration.md: slope errors ~1e-4 for this design. By hand: Sxx = 500²·82.5 =
  // 20 625 000 nT², σ_m = 0.5 nT, σ_slope = 0.5/4541.5 = 1.1010e-4.
  EXPECT_NEAR(p.A(0, 0), 1.1010e-4, 0.0001e-4);
  // b_i carries the session offset 3× over: σ(b) > 3·σ_session.
  EXPECT_GT(p.b_nT(0), 3.0 * d.session_sigma_nT);
}

TEST(Design, EffectiveSampleSigmaAndRefusals) {
  // √(5² + 6.667²/12 + 0.5²) = √(25 + 3.7041 + 0.25) = 5.3809 nT.
  const Vec3 s = effective_sample_sigma_nT(5.0, 6.667, 0.5, Mat3::Identity());
  EXPECT_NEAR(s.x(), 5.3809, 1e-4);
  PaperDesign d = paper_design();
  d.levels_nT = {1000, 1000};
  EXPECT_THROW(predict_paper_sigmas(d), CalibError);
  d = paper_design();
  d.sessions = 0;
  EXPECT_THROW(predict_paper_sigmas(d), CalibError);
}

}  // namespace
}  // namespace hb::calib
