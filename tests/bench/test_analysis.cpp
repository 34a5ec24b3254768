// The analysis of a completed run, from the store: fits and validations of every model the
// recipe names, added as rows, the same whether the run is fresh, resumed or re-analysed.
#include "bench_fixture.hpp"
#include "hb/bench/analysis.hpp"
#include "hb/bench/errors.hpp"
#include "hb/calib/design.hpp"
#include "hb/calib/paper_data.hpp"

namespace hb::bench::test {
namespace {

class Analysis : public BenchLibraryTest {};

TEST_F(Analysis, ACompletedRunIsFittedValidatedAndStoredForEveryModel) {
  auto store = open_store(db_path());
  const RunEnd end = run(store, "quick.json");
  ASSERT_EQ(end.status, "completed") << end.reason;
  EXPECT_EQ(end.verdict, Verdict::passed);
  const auto fits = store.fits(end.run_id);
  ASSERT_EQ(fits.size(), 2u);  // the recipe's model and the one it compares
  EXPECT_EQ(fits[0].model, "paper");
  EXPECT_EQ(fits[1].model, "paper-no-b");
  ASSERT_TRUE(store.latest_validation(end.run_id, "paper"));
  EXPECT_TRUE(store.latest_validation(end.run_id, "paper")->passed);
}

TEST_F(Analysis, TheDwellsAreTheCompletedOnesWithTheirRolesAndSessions) {
  auto store = open_store(db_path());
  const RunEnd end = run(store, "quick.json");
  const auto dwells = recorded_dwells(store, end.run_id);
  // quick.json: 2 zero-field sessions, 3 axes × 2 levels, 2 validation vectors.
  ASSERT_EQ(dwells.size(), 2u + 6u + 2u);
  std::size_t zero = 0, fit = 0, validation = 0;
  for (const auto& d : dwells) {
    zero += d.observation.role == calib::Role::zero_field;
    fit += d.observation.role == calib::Role::fit;
    validation += d.observation.role == calib::Role::validation;
    EXPECT_EQ(d.observation.stats.n, static_cast<std::size_t>(d.step.samples_planned));
  }
  EXPECT_EQ(zero, 2u);
  EXPECT_EQ(fit, 6u);
  EXPECT_EQ(validation, 2u);
  EXPECT_EQ(dwells[0].observation.session, 0);
  EXPECT_EQ(dwells[1].observation.session, 1);
}

TEST_F(Analysis, ReanalysisAddsRowsAndGivesTheSameParameters) {
  auto store = open_store(db_path());
  const RunEnd end = run(store, "quick.json");
  const auto first = store.latest_fit(end.run_id, "paper");
  const auto again = analyse_run(store, end.run_id, {"paper", "affine"}, "2026-01-01T00:00:00Z");
  ASSERT_EQ(again.size(), 2u);
  EXPECT_NE(again[0].fit_id, first->id);
  EXPECT_EQ(store.fits(end.run_id).size(), 4u);
  EXPECT_EQ(store.latest_fit(end.run_id, "paper")->parameters_json, first->parameters_json);
  EXPECT_TRUE(again[1].validated);
}

TEST_F(Analysis, AnUnknownModelIsBadInput) {
  auto store = open_store(db_path());
  const RunEnd end = run(store, "quick.json");
  EXPECT_THROW(analyse_run(store, end.run_id, {"polynomial"}, "t"), InputError);
}

TEST_F(Analysis, ThePaperRecipeRecoversTheSimulatedSensorWithinItsDesignUncertainty) {
  auto store = open_store(db_path());
  const RunEnd end = run(store, "hmr2300-paper.json", 5);
  ASSERT_EQ(end.verdict, Verdict::passed) << end.reason;
  // The simulated truth is the paper's eq. 11; A within 4σ of the design's prediction (24
  // parameters are checked over all the tests of this kind, so 4σ, not 2σ).
  calib::PaperDesign d;
  d.levels_nT = calib::paper_sweep_levels_nT();
  d.samples_per_step = 100;
  d.sample_sigma_nT =
      calib::effective_sample_sigma_nT(5.0, 100000.0 / 15000.0, 0.5, calib::paper_A()).maxCoeff();
  d.sessions = 10;
  d.samples_per_session = 1200;
  d.session_sigma_nT = 3.0;
  const auto predicted = calib::predict_paper_sigmas(d);
  const auto fit = store.latest_fit(end.run_id, "paper");
  const auto A = nlohmann::json::parse(fit->parameters_json).at("parameters").at("A");
  for (int i = 0; i < 3; ++i)
    for (int j = 0; j < 3; ++j)
      EXPECT_NEAR(A[static_cast<std::size_t>(i)][static_cast<std::size_t>(j)].get<double>(),
                  calib::paper_A()(i, j), 4.0 * predicted.A(i, j))
          << i << j;
}

}  // namespace
}  // namespace hb::bench::test
