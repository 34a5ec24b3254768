// What `bench check` and the station's recipe list compute of a plan: the summary and the
// prediction, in time proportional to the plan's length (docs/recipes.md).
#include <gtest/gtest.h>

#include <nlohmann/json.hpp>
#include <string>

#include "hb/app/configuration.hpp"
#include "hb/app/plan_summary.hpp"
#include "hb/app/session.hpp"
#include "hb/sequencer/recipe.hpp"

namespace hb::app {
namespace {

using nlohmann::json;

// A recipe of about `steps` plan steps: two zero-field sessions, sweeps of distinct levels on
// every axis (3 levels make 3 plan steps), one validation vector.
std::string long_recipe(std::size_t steps) {
  json sweeps = json::array();
  const std::size_t per_axis = steps / 3;
  for (std::size_t from = 1; from <= per_axis; from += 10000) {
    const std::size_t to = std::min(per_axis, from + 9999);
    sweeps.push_back({{"axis_sweep",
                       {{"axes", {"x", "y", "z"}},
                        {"levels_nT", {{"from", from}, {"to", to}, {"step", 1}}},
                        {"samples", 20}}}});
  }
  json r = {{"recipe", "long"},
            {"format_version", 1},
            {"sensor", {{"model", "HMR2300R"}, {"rate_hz", 10}, {"format", "ascii"}}},
            {"limits", {{"max_field_nT", 1e6}}},
            {"steps", json::array()}};
  r["steps"].push_back({{"zero_field", {{"sessions", 2}, {"samples", 20}}}});
  for (const auto& s : sweeps) r["steps"].push_back(s);
  r["steps"].push_back(
      {{"validate", {{"vectors_nT", {{100, 200, 300}}}, {"limit_per_axis_nT", 50}}}});
  return r.dump();
}

// The prediction fits the plan's expected run several times; every part of it must stay
// linear in the number of steps, or a long recipe holds `bench check` and the station's
// recipe list for minutes (a repeat check comparing every pair of dwells took 22 s here).
TEST(PlanSummary, ALongPlanIsPredictedInLinearTime) {
  RecipeFile recipe;
  recipe.path = "long.json";
  recipe.text = long_recipe(60000);
  recipe.plan = sequencer::load_recipe_text(recipe.text, recipe.path);
  ASSERT_GT(recipe.plan.steps.size(), 59000u);
  // How long it takes is measured by the benchmark (benchmarks/bench_check.cpp: 10 k and
  // 100 k steps); here only that a plan of that length is predicted at all.
  const json summary = plan_summary(recipe, Configuration{});
  EXPECT_TRUE(summary.at("predicted").contains("uncertainties")) << summary.at("predicted");
}

TEST(PlanSummary, APlanPastTheStepLimitIsRefusedNamingTheLimit) {
  try {
    sequencer::load_recipe_text(long_recipe(100200), "big.json");
    FAIL() << "a plan of more than 100 000 steps was accepted";
  } catch (const sequencer::RecipeError& e) {
    const std::string what = e.what();
    EXPECT_NE(what.find("100000 steps"), std::string::npos) << what;
    EXPECT_NE(what.find("steps["), std::string::npos) << what;
  }
  EXPECT_NO_THROW(sequencer::load_recipe_text(long_recipe(99000), "ok.json"));
}

TEST(PlanSummary, APlanOfMorePowerCyclesThanTheLimitIsRefusedNamingIt) {
  auto cycles = [](int n) {
    return R"({"recipe": "cycles", "format_version": 1,
      "sensor": {"model": "HMR2300R", "rate_hz": 10, "format": "ascii"},
      "steps": [{"zero_field": {"sessions": )" +
           std::to_string(n) + R"(, "power_cycle": true, "samples": 10}},
                {"axis_sweep": {"axes": ["x", "y", "z"], "levels_nT": [2000, 5000]}}]})";
  };

  EXPECT_NO_THROW(sequencer::load_recipe_text(cycles(200), "ok.json"));
  try {
    sequencer::load_recipe_text(cycles(201), "cycles.json");
    FAIL() << "201 power cycles were accepted";
  } catch (const sequencer::RecipeError& e) {
    EXPECT_EQ(std::string(e.what()),
              "cycles.json: steps[0]: makes the plan power-cycle the sensor more than 200 times, "
              "the most a recipe may");
  }
}

}  // namespace
}  // namespace hb::app
