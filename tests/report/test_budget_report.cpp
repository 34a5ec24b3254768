// The uncertainty budget as a run stores and reports it: the document's new keys, the kinds
// of validation, the prediction of bench check, corrected readings with U, and the cases
// where a figure is not determined, which every renderer must carry as such.
#include <cmath>
#include <fstream>
#include <sstream>

#include <fmt/format.h>

#include "hb/analysis/analyse.hpp"
#include "hb/analysis/correct.hpp"
#include "hb/app/plan_summary.hpp"
#include "hb/calib/design.hpp"
#include "hb/calib/paper_data.hpp"
#include "hb/common/errors.hpp"
#include "hb/instruments/sensor_catalog.hpp"
#include "hb/report/report.hpp"
#include "hb/sequencer/recipe.hpp"
#include "readable_text.hpp"
#include "run_fixture.hpp"

namespace hb::test {
namespace {

class BudgetReport : public RunFixtureTest {
 protected:
  void SetUp() override { store_.emplace(open_store(db_path())); }
  RunEnd run_with(const std::string& recipe_name, const nlohmann::json& sim) {
    NewRun r;
    r.config.sim = sim;
    r.db_path = db_path();
    RunHooks hooks;
    hooks.assume_yes = true;
    return run_recipe(*store_, load_recipe(recipe(recipe_name)), r, hooks);
  }
  std::optional<db::Store> store_;
};

TEST_F(BudgetReport, TheDocumentCarriesTheBudgetInTheShapeOfTheParameters) {
  const auto end = run(*store_, "quick.json");
  const auto doc = render_json(build_report(*store_, end.run_id, ""));
  for (const char* key : {"expanded_uncertainties", "coverage_factors", "degrees_of_freedom"}) {
    SCOPED_TRACE(key);
    for (const char* p : {"B0_nT", "b_nT", "b_ij_nT", "A", "decomposition"})
      EXPECT_TRUE(doc.at(key).contains(p)) << p;
  }
  EXPECT_EQ(doc.at("fit").at("estimator"), "session-referenced");
  // The zero-field sessions' noise: white level σ·√(2Δt) at 10 Hz (within 25 %: from the 58
  // differences of two 30-reading sessions its relative sd is 1/√116, 9 %), an Allan
  // deviation from τ = 0.1 s, a drift.
  const auto& noise = doc.at("noise");
  for (int i = 0; i < 3; ++i)
    EXPECT_NEAR(noise.at("white_nT_per_rtHz")[i].get<double>(),
                noise.at("sample_sd_nT")[i].get<double>() * std::sqrt(0.2),
                0.25 * noise.at("sample_sd_nT")[i].get<double>() * std::sqrt(0.2));
  EXPECT_NEAR(noise.at("allan")[0].at("tau_s").get<double>(), 0.1, 1e-6);
  EXPECT_EQ(noise.at("drift_nT_per_min").size(), 3u);
  EXPECT_EQ(doc.at("parameters").at("decomposition").at("scale").size(), 3u);
  EXPECT_EQ(doc.at("covariance").at("matrix").size(), 21u);
  EXPECT_EQ(doc.at("covariance").at("parameters").at(20), "A_zz");
  // U = k·u, key for key; quick.json has 2 zero-field sessions: B0's k is Student's t for 1 dof.
  const auto& U = doc.at("expanded_uncertainties");
  const auto& k = doc.at("coverage_factors");
  const auto& u = doc.at("uncertainties");
  for (std::size_t i = 0; i < 3; ++i) {
    EXPECT_NEAR(U.at("B0_nT")[i].get<double>(),
                k.at("B0_nT")[i].get<double>() * u.at("B0_nT")[i].get<double>(), 1e-9);
    EXPECT_NEAR(k.at("B0_nT")[i].get<double>(), 12.7062, 1e-4);
  }
  for (const auto& v : doc.at("validation").at("vectors")) {
    EXPECT_EQ(v.at("U_nT").size(), 3u);
    EXPECT_EQ(v.at("kind"), "in-session");
    EXPECT_TRUE(v.at("decision") == "pass" || v.at("decision") == "conditional") << v;
  }
  EXPECT_EQ(doc.at("validation").at("kind"), "in-session");
  EXPECT_TRUE(doc.at("repeatability").at("sd_nT").is_array());
  EXPECT_EQ(doc.at("repeatability").at("dof"), 1.0);
  // It reads back as it was written.
  const FitSummary back = FitSummary::from_json(doc, "doc");
  ASSERT_EQ(back.budget.size(), build_report(*store_, end.run_id, "").parameters.budget.size());
  EXPECT_EQ(back.estimator, calib::Estimator::session_referenced);
}

TEST_F(BudgetReport, TheFloorRecipeValidatesAfterAFreshPowerUpAndSaysSo) {
  const auto end = run(*store_, "hmr2300-floor.json", 3);
  ASSERT_STREQ(common::to_string(end.status), "completed") << end.reason;
  const Report r = build_report(*store_, end.run_id, "");
  ASSERT_TRUE(r.validation);
  EXPECT_EQ(overall_kind(*r.validation), "after a fresh power-up");
  EXPECT_EQ(overall_decision(*r.validation), Decision::pass);
  const std::string text = render_text(r), md = render_markdown(r);
  EXPECT_NE(text.find("after a fresh power-up"), std::string::npos) << text;
  EXPECT_NE(md.find("after a fresh power-up"), std::string::npos);
  EXPECT_NE(md.find("## Uncertainty budget"), std::string::npos);
  EXPECT_NE(md.find("guarded acceptance"), std::string::npos);
  // 10 sessions: the repeatability has 9 dof, and a vector's U is led by it: k near t(9).
  for (const auto& v : r.validation->vectors) {
    ASSERT_TRUE(v.U_nT);
    EXPECT_GT(v.U_nT->minCoeff(), 1.96 * 2.0);  // at least k·σ for σ ≥ 2 nT of 3 nT
  }
}

// The same noiseless sensor read in counts, as a real one is: every dwell reads one count, and
// its mean keeps the rounding of the field, q/√12, which the budget now carries instead of a
// false precision of 0. A corrected vector's U holds at least its own reading's rounding.
TEST_F(BudgetReport, ANoiselessSensorReadInCountsCarriesItsRounding) {
  const nlohmann::json sim = {{"sensor", {{"noise_nT", 0.0}, {"session_sigma_nT", 0.0}}},
                              {"coil", {{"noise_nT", 0.0}}}};
  const auto end = run_with("quick.json", sim);
  ASSERT_STREQ(common::to_string(end.status), "completed") << end.reason;
  const Report r = build_report(*store_, end.run_id, "");
  const auto doc = render_json(r);
  ASSERT_FALSE(doc.at("uncertainties").at("A")[0][0].is_null()) << doc.dump();
  ASSERT_TRUE(r.validation);
  const double rounding = instruments::kHmr2300.nT_per_count / std::sqrt(12.0);
  for (const auto& v : r.validation->vectors) {
    ASSERT_TRUE(v.U_nT);
    EXPECT_GT(v.U_nT->minCoeff(), 1.96 * rounding);
  }
}

TEST_F(BudgetReport, OneZeroFieldSessionLeavesTheReadingsUNotDetermined) {
  const std::string path = dir_.file("one-session.json");
  auto text = sequencer::read_text_file(recipe("quick.json"));
  const std::string from = "\"sessions\": 2", to = "\"sessions\": 1";
  text.replace(text.find(from), from.size(), to);
  std::ofstream(path) << text;
  NewRun r;
  r.db_path = db_path();
  RunHooks hooks;
  hooks.assume_yes = true;
  const auto end = run_recipe(*store_, load_recipe(path), r, hooks);
  ASSERT_STREQ(common::to_string(end.status), "completed") << end.reason;
  const Report rep = build_report(*store_, end.run_id, "");
  EXPECT_EQ(rep.parameters.diagnostics.front().code, "single_session");
  EXPECT_TRUE(std::isnan(rep.parameters.expanded->B0_nT(0)));
  EXPECT_TRUE(std::isfinite(rep.parameters.expanded->A(0, 0)));
  for (const auto& v : rep.validation->vectors) EXPECT_FALSE(v.U_nT);
  // In words for a person; the code stays in the JSON document.
  EXPECT_NE(render_markdown(rep).find("One zero-field session"), std::string::npos);
  EXPECT_EQ(render_markdown(rep).find("single\\_session"), std::string::npos);
  // On a customer's document an undetermined figure is n/d, in every format.
  EXPECT_FALSE(says_nan(render_text(rep)));
  for (const auto& [format, text] : readable_text(rep, dir_.file("readable"))) {
    EXPECT_FALSE(says_nan(text)) << format << ":\n" << text;
    if (format != "json") {
      EXPECT_NE(text.find("n/d"), std::string::npos) << format;
    }
  }
}

// A sensor whose x offset sits near the HMR2300's ±200 000 nT full scale: the x sweep's top
// levels clip. Those dwells are flagged and left out of the fit, so x's line is fitted on the
// levels that did not clip and A_xx stays the sensor's.
TEST_F(BudgetReport, ASaturatedAxisIsFlaggedAndItsClippedDwellsLeftOutOfTheFit) {
  const auto end =
      run_with("hmr2300-paper.json", {{"sensor", {{"B0_nT", {197000.0, 1320.0, -444.0}}}}});
  ASSERT_STREQ(common::to_string(end.status), "completed") << end.reason;
  const Report rep = build_report(*store_, end.run_id, "");
  std::size_t left_out = 0, flagged = 0;
  for (const auto& d : rep.parameters.diagnostics)
    if (d.code == "saturation") {
      ++flagged;
      left_out += d.message.find("left out of the fit") != std::string::npos;
    }
  // 197 000 + A_xx·B_x reaches 200 000 from B_x ≈ 3100 nT: the x levels 3500 to 5000 clip,
  // and so do the Table-1 vectors with x = 4000 nT, which are flagged and kept.
  EXPECT_GE(left_out, 4u);
  EXPECT_LE(left_out, 5u);
  EXPECT_GT(flagged, left_out);
  // The truth's A_xx is 0.96 (docs/simulation.md): what a clipped line would bend to 0.57.
  EXPECT_NEAR(rep.parameters.A(0, 0), 0.96, 0.01);
  EXPECT_NE(render_markdown(rep).find("Saturation"), std::string::npos);
}

// The comparison recommends by cross-validation. On the paper's sweeps (all of one sign) the
// affine model's offset absorbs b: its leave-one-out error ties the paper model's, so the
// recipe's model stays recommended.
TEST_F(BudgetReport, TheComparisonRecommendsByLeaveOneOutAndKeepsTheRecipesModelOnATie) {
  const auto end = run(*store_, "hmr2300-paper.json");
  const Report rep = build_report(*store_, end.run_id, "");
  ASSERT_EQ(rep.comparison.size(), 3u);
  std::map<std::string, const ModelComparison*> by;
  for (const auto& c : rep.comparison) by[c.model] = &c;
  for (const char* m : {"paper", "paper-no-b", "affine"}) ASSERT_TRUE(by.at(m)->loo_cv_rms_nT) << m;
  // paper-no-b fits the same lines (it leaves b out of the correction only): the same error.
  EXPECT_DOUBLE_EQ(*by.at("paper-no-b")->loo_cv_rms_nT, *by.at("paper")->loo_cv_rms_nT);
  EXPECT_LT(*by.at("affine")->loo_cv_rms_nT, 1.2 * *by.at("paper")->loo_cv_rms_nT);
  EXPECT_TRUE(by.at("paper")->recommended);
  EXPECT_FALSE(by.at("paper-no-b")->recommended);
  EXPECT_FALSE(by.at("affine")->recommended);
  EXPECT_TRUE(by.at("affine")->validation_rms_nT);  // shown beside it
}

// bench check --json: the design's prediction. For the paper design the slopes' σ is the
// closed form σ_m/√Sxx of each axis's per-sample σ, and B0's √(v/K), exactly.
TEST_F(BudgetReport, CheckPredictsTheDesignsUncertainties) {
  const auto p = plan_summary(load_recipe(recipe("hmr2300-paper.json")), Configuration{});
  const auto& predicted = p.at("predicted");
  const calib::Vec3 sigma =
      calib::effective_sample_sigma_nT(5.0, 100000.0 / 15000.0, 0.5, calib::paper_A());
  for (int i = 0; i < 3; ++i) {
    calib::PaperDesign d;
    d.levels_nT = calib::paper_sweep_levels_nT();
    d.samples_per_step = 100;
    d.sample_sigma_nT = sigma(i);
    d.sessions = 10;
    d.samples_per_session = 1200;
    d.session_sigma_nT = 3.0;
    const auto closed = calib::predict_paper_sigmas(d);
    const auto ui = static_cast<std::size_t>(i);
    for (std::size_t j = 0; j < 3; ++j)
      EXPECT_NEAR(predicted.at("uncertainties").at("A")[ui][j].get<double>(), closed.A(i, 0),
                  1e-9 * closed.A(i, 0));
    EXPECT_NEAR(predicted.at("uncertainties").at("B0_nT")[ui].get<double>(), closed.B0_nT(i),
                1e-9 * closed.B0_nT(i));
  }
  // In session the calibration beats the true parameters (its B0 holds part of that session's
  // offset); after a fresh power-up it is √(1 + 1/K) above them and more.
  const auto floor = plan_summary(load_recipe(recipe("hmr2300-floor.json")), Configuration{});
  for (std::size_t k = 0; k < 3; ++k) {
    EXPECT_LT(predicted.at("validation_rms_nT")[k].get<double>(),
              predicted.at("floor_rms_nT")[k].get<double>());
    const double fresh = floor.at("predicted").at("validation_rms_nT")[k].get<double>();
    const double oracle = floor.at("predicted").at("floor_rms_nT")[k].get<double>();
    EXPECT_GT(fresh, oracle * std::sqrt(1.1) * 0.999);
    EXPECT_LT(fresh, oracle * 1.1);
  }
}

TEST_F(BudgetReport, CorrectWithUncertaintyAddsUPerRowAndRefusesADocumentWithoutBudget) {
  const auto end = run(*store_, "quick.json");
  const auto doc = render_json(build_report(*store_, end.run_id, ""));
  const auto cal = calibration_from_document(doc, "doc", "");
  const auto budget = correction_budget_from_document(doc, "doc");
  std::istringstream in("x_nT,y_nT,z_nT\n263.3,3168.3,2555.3\n");
  const std::string out = correct_csv(in, "in", cal, &budget);
  EXPECT_EQ(out.substr(0, out.find('\n')),
            "x_nT,y_nT,z_nT,x_corr_nT,y_corr_nT,z_corr_nT,x_U_nT,y_U_nT,z_U_nT");
  // One reading after a fresh power-up: the expanded figure from the library, to 3 decimals.
  const auto U = calib::correction_uncertainty(cal, budget.components,
                                               calib::Vec3(263.3, 3168.3, 2555.3), budget.reading);
  EXPECT_NE(out.find(fmt::format(",{:.3f},{:.3f},{:.3f}\n", U[0].U, U[1].U, U[2].U)),
            std::string::npos)
      << out;
  const nlohmann::json by_hand = {
      {"model", "paper"},
      {"parameters",
       {{"B0_nT", {0, 0, 0}}, {"b_nT", {0, 0, 0}}, {"A", {{1, 0, 0}, {0, 1, 0}, {0, 0, 1}}}}}};
  try {
    correction_budget_from_document(by_hand, "hand.json");
    FAIL() << "a document without a budget was accepted";
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("hand.json: uncertainty_budget: missing"),
              std::string::npos)
        << e.what();
  }
}

}  // namespace
}  // namespace hb::test
