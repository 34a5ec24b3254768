// The analysis of a completed run, from the store: fits and validations of every model the
// recipe names, added as rows, the same whether the run is fresh, resumed or re-analysed.
#include "hb/analysis/analyse.hpp"
#include "hb/calib/design.hpp"
#include "hb/calib/paper_data.hpp"
#include "hb/common/errors.hpp"
#include "run_fixture.hpp"

#include <sqlite3.h>

namespace hb::test {
namespace {

class Analysis : public RunFixtureTest {};

TEST_F(Analysis, ACompletedRunIsFittedValidatedAndStoredForEveryModel) {
  auto store = open_store(db_path());
  const RunEnd end = run(store, "quick.json");
  ASSERT_STREQ(common::to_string(end.status), "completed") << end.reason;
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
  auto inputs = stored_analysis_inputs(store, *store.run(end.run_id));
  inputs.models = {calib::Model::paper, calib::Model::affine};
  const auto again = analyse_run(store, end.run_id, inputs, "2026-01-01T00:00:00Z");
  ASSERT_EQ(again.size(), 2u);
  EXPECT_NE(again[0].fit_id, first->id);
  EXPECT_EQ(store.fits(end.run_id).size(), 4u);
  EXPECT_EQ(store.latest_fit(end.run_id, "paper")->parameters_json, first->parameters_json);
  EXPECT_TRUE(again[1].decision.has_value());
}

TEST_F(Analysis, ARunStoresItsTypedInputsWhenItStarts) {
  auto store = open_store(db_path());
  const RunEnd end = run(store, "quick.json");
  const auto stored = store.analysis_inputs(end.run_id);
  ASSERT_TRUE(stored);
  // quick.json: the paper model, compared with paper-no-b, on the default estimator; the
  // built-in station has no Type-B terms.
  EXPECT_EQ(stored->models, (std::vector<std::string>{"paper", "paper-no-b"}));
  EXPECT_EQ(stored->estimator, "session-referenced");
  const AnalysisInputs inputs = from_record(*stored);
  EXPECT_EQ(inputs.models,
            (std::vector<calib::Model>{calib::Model::paper, calib::Model::paper_no_b}));
  EXPECT_EQ(inputs.estimator, calib::Estimator::session_referenced);
  EXPECT_EQ(inputs.terms, UncertaintyTerms{});
  EXPECT_EQ(to_record(end.run_id, inputs).models, stored->models);
}

TEST_F(Analysis, ARunRecordedBeforeInputsWereStoredGetsThemOnceFromItsRecipe) {
  auto store = open_store(db_path());
  const RunEnd end = run(store, "quick.json");
  // As a file of schema version 4 holds such a run: no row of inputs.
  sqlite3* db = nullptr;
  ASSERT_EQ(sqlite3_open(db_path().c_str(), &db), SQLITE_OK);
  ASSERT_EQ(sqlite3_exec(db, "DELETE FROM analysis_inputs", nullptr, nullptr, nullptr), SQLITE_OK);
  sqlite3_close(db);
  ASSERT_FALSE(store.analysis_inputs(end.run_id));
  const AnalysisInputs inputs = stored_analysis_inputs(store, *store.run(end.run_id));
  EXPECT_EQ(inputs.models,
            (std::vector<calib::Model>{calib::Model::paper, calib::Model::paper_no_b}));
  ASSERT_TRUE(store.analysis_inputs(end.run_id));  // kept, like a new run's
}

TEST_F(Analysis, StoredInputsNamingAModelThisVersionDoesNotKnowAreBadInput) {
  auto store = open_store(db_path());
  const RunEnd end = run(store, "quick.json");
  auto record = *store.analysis_inputs(end.run_id);
  record.models = {"polynomial"};
  EXPECT_THROW(from_record(record), InputError);
  record.models = {"paper"};
  record.estimator = "median";
  EXPECT_THROW(from_record(record), InputError);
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
}  // namespace hb::test
