// `bench check`'s prediction against the length of the plan: the whole summary (plan, steps
// and predicted uncertainties, what the station lists for each recipe) for 10 000 and 100 000
// steps, the most a recipe may have; and the prediction alone (calib::predict) on up to a
// million dwells. Both should grow in proportion (the reported complexity: O(N)).
//
//   bench_check --benchmark_filter=Summary      # the recipe path only
#include <benchmark/benchmark.h>

#include <algorithm>
#include <nlohmann/json.hpp>
#include <string>

#include "hb/app/configuration.hpp"
#include "hb/app/plan_summary.hpp"
#include "hb/app/session.hpp"
#include "hb/calib/design.hpp"
#include "hb/sequencer/recipe.hpp"

namespace {

using nlohmann::json;

// Two zero-field sessions, sweeps of distinct levels on every axis, one validation vector:
// about `steps` plan steps.
std::string recipe_of(std::size_t steps) {
  json r = {{"recipe", "long"},
            {"format_version", 1},
            {"sensor", {{"model", "HMR2300R"}, {"rate_hz", 10}, {"format", "ascii"}}},
            {"limits", {{"max_field_nT", 1e6}}},
            {"steps", json::array({{{"zero_field", {{"sessions", 2}, {"samples", 20}}}}})}};
  const std::size_t per_axis = (steps - 3) / 3;
  for (std::size_t from = 1; from <= per_axis; from += 10000)
    r["steps"].push_back(
        {{"axis_sweep",
          {{"axes", {"x", "y", "z"}},
           {"levels_nT", {{"from", from}, {"to", std::min(per_axis, from + 9999)}, {"step", 1}}},
           {"samples", 20}}}});
  r["steps"].push_back(
      {{"validate", {{"vectors_nT", {{100, 200, 300}}}, {"limit_per_axis_nT", 50}}}});
  return r.dump();
}

void BM_CheckSummary(benchmark::State& state) {
  hb::app::RecipeFile recipe;
  recipe.path = "long.json";
  recipe.text = recipe_of(static_cast<std::size_t>(state.range(0)));
  recipe.plan = hb::sequencer::load_recipe_text(recipe.text, recipe.path);
  const hb::app::Configuration config;
  for (auto _ : state) benchmark::DoNotOptimize(hb::app::plan_summary(recipe, config));
  state.SetComplexityN(static_cast<int64_t>(recipe.plan.steps.size()));
}
BENCHMARK(BM_CheckSummary)
    ->Arg(10000)
    ->Arg(100000)
    ->Unit(benchmark::kMillisecond)
    ->Complexity(benchmark::oN);

void BM_Predict(benchmark::State& state) {
  const auto n = static_cast<std::size_t>(state.range(0));
  using hb::calib::Role;
  std::vector<hb::calib::PlannedDwell> plan;
  plan.push_back({Role::zero_field, hb::calib::Vec3::Zero(), 20, 0, 1});
  plan.push_back({Role::zero_field, hb::calib::Vec3::Zero(), 20, 1, 2});
  for (std::size_t k = 0; plan.size() + 1 < n; ++k)
    plan.push_back({Role::fit,
                    hb::calib::Vec3::Unit(static_cast<int>(k % 3)) * static_cast<double>(1 + k / 3),
                    20, -1, 2});
  plan.push_back({Role::validation, hb::calib::Vec3(100, 200, 300), 20, -1, 2});
  for (auto _ : state)
    benchmark::DoNotOptimize(hb::calib::predict(hb::calib::Model::paper, plan, {}, {}));
  state.SetComplexityN(static_cast<int64_t>(plan.size()));
}
BENCHMARK(BM_Predict)
    ->Arg(10000)
    ->Arg(100000)
    ->Arg(1000000)
    ->Unit(benchmark::kMillisecond)
    ->Complexity(benchmark::oN);

}  // namespace

BENCHMARK_MAIN();
