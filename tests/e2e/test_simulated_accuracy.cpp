// docs/calibration.md "Accuracy on simulated data": the paper recipe on the simulated bench,
// repeated over seeds, recovers B0, b_ij and A with errors whose spread is the one the design
// predicts, and the k-σ intervals cover the truth at the expected rate. In-process (plan,
// run engine, simulated instruments, calib) so a hundred runs take a few seconds.
#include <gtest/gtest.h>

#include <cmath>

#include "hb/calib/design.hpp"
#include "hb/calib/fit.hpp"
#include "hb/calib/paper_data.hpp"
#include "hb/calib/step_stats.hpp"
#include "hb/sequencer/recipe.hpp"
#include "hb/sequencer/run.hpp"
#include "hb/sim/sim_instruments.hpp"
#include "sim_runs.hpp"

namespace hb::e2e {
namespace {

calib::FitResult run_and_fit(const sequencer::Plan& plan, std::uint64_t seed,
                             calib::Estimator estimator) {
  sim::SimConfig config;
  config.seed = seed;
  calib::FitOptions options;
  options.estimator = estimator;
  return calib::fit(calib::Model::paper, run_on_sim(plan, config), options);
}

// The paper's own estimator (intercepts against B0), whose errors the paper design predicts.
TEST(SimulatedAccuracy, PaperRecipeErrorsHaveTheDesignSpreadOverSeeds) {
  const auto plan =
      sequencer::load_recipe_file(std::string(HB_SOURCE_DIR) + "/recipes/hmr2300-paper.json");
  const calib::Mat3 A = calib::paper_A();
  calib::Mat3 b_ij;
  for (int j = 0; j < 3; ++j) b_ij.col(j) = calib::paper_b_nT() / 3.0;  // docs/simulation.md
  calib::PaperDesign d;
  d.levels_nT = calib::paper_sweep_levels_nT();
  d.samples_per_step = 100;
  d.sample_sigma_nT = calib::effective_sample_sigma_nT(5.0, 100000.0 / 15000.0, 0.5, A).maxCoeff();
  d.sessions = 10;
  d.samples_per_session = 1200;
  d.session_sigma_nT = 3.0;
  const auto sigma = calib::predict_paper_sigmas(d);

  constexpr int kSeeds = 60;
  // z-scores (error / predicted σ) pooled per parameter family.
  std::vector<double> zA, zB0, zbij;
  for (int seed = 1; seed <= kSeeds; ++seed) {
    const auto r = run_and_fit(plan, static_cast<std::uint64_t>(seed), calib::Estimator::paper);
    const auto& c = r.calibration;
    for (int i = 0; i < 3; ++i) {
      zB0.push_back((c.B0_nT()[i] - calib::paper_B0_nT()[i]) / sigma.B0_nT[i]);
      for (int j = 0; j < 3; ++j) {
        zA.push_back((c.A()(i, j) - A(i, j)) / sigma.A(i, j));
        zbij.push_back(((*c.b_ij_nT())(i, j) - b_ij(i, j)) / sigma.b_ij_nT(i, j));
      }
    }
  }
  auto rms = [](const std::vector<double>& z) {
    double s = 0;
    for (double v : z) s += v * v;
    return std::sqrt(s / static_cast<double>(z.size()));
  };
  auto covered = [](const std::vector<double>& z, double k) {
    return static_cast<double>(
               std::count_if(z.begin(), z.end(), [k](double v) { return std::abs(v) <= k; })) /
           static_cast<double>(z.size());
  };
  // A: the predicted σ is exact for white noise, so the RMS z-score is 1 within its sampling
  // error 1/√(2n) (n = 540: ±3·0.030), and the 2σ interval covers 95.4 % within 3 binomial σ
  // (√(0.954·0.046/540) = 0.009).
  RecordProperty("rms_zA", std::to_string(rms(zA)));
  RecordProperty("rms_zB0", std::to_string(rms(zB0)));
  RecordProperty("rms_zbij", std::to_string(rms(zbij)));
  RecordProperty("cov2_A", std::to_string(covered(zA, 2.0)));
  EXPECT_NEAR(rms(zA), 1.0, 3.0 / std::sqrt(2.0 * static_cast<double>(zA.size())));
  EXPECT_GE(covered(zA, 2.0), 0.954 - 3 * 0.009);
  EXPECT_GE(covered(zA, 3.0), 0.9973 - 3 * std::sqrt(0.9973 * 0.0027 / 540.0));
  // B0: 10 sessions' offsets average to σ_session/√10, as predicted (n = 180: ±3·0.053).
  EXPECT_NEAR(rms(zB0), 1.0, 3.0 / std::sqrt(2.0 * static_cast<double>(zB0.size())));
  // b_ij: predicted with the sweep session as a fresh draw, σ²(1 + 1/n); the sweeps here run
  // in the last zero-field session, whose offset is part of the mean: σ²(1 − 1/n), so the
  // RMS z-score is √(0.9/1.1) ≈ 0.90 (±3·0.90/√(2·540) = ±0.08) and coverage is at least
  // nominal.
  EXPECT_NEAR(rms(zbij), std::sqrt(0.9 / 1.1), 0.08);
  EXPECT_GE(covered(zbij, 2.0), 0.954 - 3 * 0.009);
}

}  // namespace
}  // namespace hb::e2e
