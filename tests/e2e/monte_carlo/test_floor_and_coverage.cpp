// Monte-Carlo over seeds of the paper's procedure on the simulated bench (docs/calibration.md
// "What the budget is checked against"): for the default sensor and one of different truth,
// validated in the sweeps' session and after a fresh power-up, the session-referenced
// calibration's validation error is the one its design predicts, at the floor that correcting
// with the true parameters gives; the expanded uncertainties cover the truth (parameters) and
// the validation errors at 95 %; and the σ the design predicts is the spread of the errors.
// Every tolerance is that of the check itself over the trials it has.
#include <gtest/gtest.h>

#include <cmath>
#include <ostream>
#include <string>

#include "hb/calib/design.hpp"
#include "hb/calib/fit.hpp"
#include "hb/calib/uncertainty.hpp"
#include "hb/instruments/sensor_catalog.hpp"
#include "hb/sequencer/recipe.hpp"
#include "sim_runs.hpp"

namespace hb::e2e {
namespace {

constexpr int kSeeds = 100;
// Four standard deviations: some forty checks at once, each false with probability ~6e-5.
constexpr double kSigmas = 4.0;
constexpr double kCoverage = 0.95;

sim::SensorTruth own_sensor() {
  sim::SensorTruth t;
  t.serial = "SIM-OWN-7";
  t.B0_nT = {1500.0, -300.0, 820.0};
  t.b_ij_nT = {{{-6.0, 3.0, -9.0}, {8.0, -2.0, 4.0}, {1.0, 7.0, -11.0}}};
  t.A = {{{1.03, 0.012, -0.025}, {-0.018, 0.97, 0.031}, {0.022, -0.04, 1.01}}};
  t.noise_nT = 8.0;
  t.session_sigma_nT = 5.0;
  return t;
}

// Quieter than a count (6.67 nT): most dwells read one count throughout, so their means keep
// the rounding of the field, which no number of readings removes.
sim::SensorTruth quiet_sensor() {
  sim::SensorTruth t;
  t.serial = "SIM-QUIET-3";
  t.noise_nT = 0.5;
  t.session_sigma_nT = 3.0;
  return t;
}

struct Case {
  std::string recipe;
  sim::SensorTruth truth;
  bool fresh_power_up;
};

// For the test list: the recipe and the sensor, not the bytes of the truth.
void PrintTo(const Case& c, std::ostream* os) { *os << c.recipe << " on " << c.truth.serial; }

std::string case_name(const testing::TestParamInfo<Case>& info) {
  const std::string& serial = info.param.truth.serial;
  return (serial == "SIM-0001"      ? std::string("DefaultSensor")
          : serial == "SIM-QUIET-3" ? std::string("QuietSensor")
                                    : std::string("OwnSensor")) +
         (info.param.fresh_power_up ? "AfterAFreshPowerUp" : "InSession");
}

// Counts of |error| <= U, and sums of squared errors.
struct Tally {
  double inside = 0, n = 0;
  void add(double error, double U) {
    n += 1;
    inside += std::abs(error) <= U ? 1 : 0;
  }
  double fraction() const { return inside / n; }
};

class FloorAndCoverage : public testing::TestWithParam<Case> {};

TEST_P(FloorAndCoverage, OverSeeds) {
  const Case& c = GetParam();
  const auto plan =
      sequencer::load_recipe_file(std::string(HB_SOURCE_DIR) + "/recipes/" + c.recipe);
  const TrueParameters truth = true_parameters(c.truth);
  const calib::Calibration oracle =
      calib::Calibration::from_b_ij(calib::Model::paper, truth.B0_nT, truth.b_ij_nT, truth.A);

  // What the design predicts for this sensor (bench check prints the same).
  sim::SimConfig config;
  config.sensor = c.truth;
  calib::NoiseModel noise;
  noise.A = truth.A;
  const double counts = c.truth.quantize ? instruments::kHmr2300.nT_per_count : 0.0;
  noise.sample_sigma_nT =
      calib::effective_sample_sigma_nT(c.truth.noise_nT, counts, config.coil.noise_nT, truth.A);
  noise.rounding_nT =
      calib::dwell_rounding_nT(c.truth.noise_nT, counts, config.coil.noise_nT, truth.A);
  noise.session_sigma_nT = c.truth.session_sigma_nT;
  std::vector<calib::PlannedDwell> dwells;
  for (const auto& s : plan.steps)
    if (const auto role = sequencer::calib_role(s.role);
        s.kind == sequencer::StepKind::dwell && role)
      dwells.push_back({*role, calib::Vec3(s.field_nT[0], s.field_nT[1], s.field_nT[2]), s.samples,
                        s.session, s.power_session});
  const calib::Prediction predicted = calib::predict(calib::Model::paper, dwells, noise, {});

  Tally cover_B0, cover_b, cover_A, cover_validation;
  double z2_B0 = 0, z2_b = 0, z2_A = 0;
  calib::Vec3 ms = calib::Vec3::Zero(), ms_oracle = calib::Vec3::Zero(),
              ms_paper = calib::Vec3::Zero();
  double n_vectors = 0;
  calib::FitOptions paper_way;
  paper_way.estimator = calib::Estimator::paper;
  for (int seed = 1; seed <= kSeeds; ++seed) {
    config.seed = static_cast<std::uint64_t>(seed);
    const auto obs = run_on_sim(plan, config);
    const calib::FitResult r = calib::fit(calib::Model::paper, obs);
    const calib::FitResult paper = calib::fit(calib::Model::paper, obs, paper_way);
    const auto budget = calib::parameter_budget(r.calibration.A(), r.components);
    const auto& cal = r.calibration;
    for (int i = 0; i < 3; ++i) {
      const double e0 = cal.B0_nT()(i) - truth.B0_nT(i);
      cover_B0.add(e0, budget.U.B0_nT(i));
      z2_B0 += std::pow(e0 / predicted.budget.u.B0_nT(i), 2);
      for (int j = 0; j < 3; ++j) {
        const double eb = (*cal.b_ij_nT())(i, j) - truth.b_ij_nT(i, j);
        const double ea = cal.A()(i, j) - truth.A(i, j);
        cover_b.add(eb, budget.U.b_ij_nT(i, j));
        cover_A.add(ea, budget.U.A(i, j));
        z2_b += std::pow(eb / predicted.budget.u.b_ij_nT(i, j), 2);
        z2_A += std::pow(ea / predicted.budget.u.A(i, j), 2);
      }
    }
    for (const auto& o : obs) {
      if (o.role != calib::Role::validation) continue;
      const calib::Vec3 W = o.stats.mean_nT;
      const calib::Vec3 e = cal.correct(W) - o.applied_nT;
      const auto U = calib::correction_uncertainty(
          cal, r.components, W,
          calib::reading_terms(r, o.stats.sem_nT.cwiseAbs2(), static_cast<double>(o.stats.n - 1)));
      for (int k = 0; k < 3; ++k) {
        ASSERT_TRUE(U[static_cast<std::size_t>(k)].determined());
        cover_validation.add(e(k), U[static_cast<std::size_t>(k)].U);
      }
      ms += e.cwiseAbs2();
      ms_oracle += (oracle.correct(W) - o.applied_nT).cwiseAbs2();
      ms_paper += (paper.calibration.correct(W) - o.applied_nT).cwiseAbs2();
      n_vectors += 1;
    }
  }
  const calib::Vec3 rms = (ms / n_vectors).cwiseSqrt();
  const calib::Vec3 rms_oracle = (ms_oracle / n_vectors).cwiseSqrt();
  const calib::Vec3 rms_paper = (ms_paper / n_vectors).cwiseSqrt();
  for (int k = 0; k < 3; ++k) {
    RecordProperty("rms_" + std::to_string(k), std::to_string(rms(k)));
    RecordProperty("rms_oracle_" + std::to_string(k), std::to_string(rms_oracle(k)));
    RecordProperty("rms_paper_estimator_" + std::to_string(k), std::to_string(rms_paper(k)));
  }
  RecordProperty("coverage_B0", std::to_string(cover_B0.fraction()));
  RecordProperty("coverage_b_ij", std::to_string(cover_b.fraction()));
  RecordProperty("coverage_A", std::to_string(cover_A.fraction()));
  RecordProperty("coverage_validation", std::to_string(cover_validation.fraction()));

  // Parameters: each family's coverage is binomial over its independent draws (the lines, and
  // the axes of B0, are independent), within kSigmas of 95 %.
  auto binomial = [](const Tally& t) {
    return kSigmas * std::sqrt(kCoverage * (1 - kCoverage) / t.n);
  };
  EXPECT_NEAR(cover_B0.fraction(), kCoverage, binomial(cover_B0));
  EXPECT_NEAR(cover_b.fraction(), kCoverage, binomial(cover_b));
  EXPECT_NEAR(cover_A.fraction(), kCoverage, binomial(cover_A));
  // Validation: a seed's vectors share one power-up offset per axis, so the independent draws
  // are 3 per seed, not 3 per vector. After a fresh power-up U is exact (the offset a user
  // meets, σ²(1 + 1/K), estimated with K − 1 dof: Student's t); in the sweeps' own session the
  // error leaves out most of that offset (σ²(1 − 1/K)) while U, written for a user, keeps it.
  Tally draws = cover_validation;
  draws.n = 3.0 * kSeeds;
  if (c.fresh_power_up) {
    EXPECT_NEAR(cover_validation.fraction(), kCoverage, binomial(draws));
  } else {
    EXPECT_GE(cover_validation.fraction(), kCoverage - binomial(draws));
  }

  // The predicted σ is the spread: pooled RMS z-scores are 1 within kSigmas/√(2m) for m
  // independent errors (m = seeds × parameters of the family).
  auto rms_z = [](double z2, double m) { return std::sqrt(z2 / m); };
  EXPECT_NEAR(rms_z(z2_A, 9.0 * kSeeds), 1.0, kSigmas / std::sqrt(2.0 * 9 * kSeeds));
  EXPECT_NEAR(rms_z(z2_b, 9.0 * kSeeds), 1.0, kSigmas / std::sqrt(2.0 * 9 * kSeeds));
  EXPECT_NEAR(rms_z(z2_B0, 3.0 * kSeeds), 1.0, kSigmas / std::sqrt(2.0 * 3 * kSeeds));

  // The validation RMS error and the floor are the predicted ones: per axis one independent
  // offset per seed dominates, so an RMS over seeds has relative sd 1/√(2(n − 1)).
  const double rel = kSigmas / std::sqrt(2.0 * (kSeeds - 1));
  for (int k = 0; k < 3; ++k) {
    EXPECT_NEAR(rms(k) / predicted.validation_rms_nT(k), 1.0, rel) << "axis " << k;
    EXPECT_NEAR(rms_oracle(k) / predicted.floor_rms_nT(k), 1.0, rel) << "axis " << k;
  }
  // At the floor: after a fresh power-up the calibration adds only its own B0's error,
  // √(1 + 1/K) = 1.05 for K = 10; in session the floor's offset is partly in B0 and the
  // calibration does better than the true parameters. The paper's estimator, whose b_i
  // carries the sweep session's offset three times, is about twice the floor in session.
  for (int k = 0; k < 3; ++k) {
    EXPECT_LT(rms(k), 1.1 * rms_oracle(k) * (1 + rel)) << "axis " << k;
    if (!c.fresh_power_up) {
      EXPECT_GT(rms_paper(k), 1.5 * rms(k)) << "axis " << k;
    }
  }
}

INSTANTIATE_TEST_SUITE_P(PaperProcedure, FloorAndCoverage,
                         testing::Values(Case{"hmr2300-paper.json", sim::SensorTruth{}, false},
                                         Case{"hmr2300-floor.json", sim::SensorTruth{}, true},
                                         Case{"hmr2300-paper.json", own_sensor(), false},
                                         Case{"hmr2300-floor.json", own_sensor(), true}),
                         case_name);

// Not met yet, so not run by default (--gtest_also_run_disabled_tests runs it): with rounding
// in each dwell's uncertainty the quiet sensor's corrected readings are covered (97 %), but the
// rounding that stays in the calibration dwells' own means puts the validation error at about
// 1.5× the floor and leaves A's σ some 17 % low, which only a dither of the field during each
// dwell can average away (docs/calibration.md, "Rounding").
INSTANTIATE_TEST_SUITE_P(DISABLED_QuietSensor, FloorAndCoverage,
                         testing::Values(Case{"hmr2300-floor.json", quiet_sensor(), true}),
                         case_name);

}  // namespace
}  // namespace hb::e2e
