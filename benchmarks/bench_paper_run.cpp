// The main job on the virtual clock: `bench run recipes/hmr2300-paper.json` as a user runs it
// (a fresh database, the run, the fits, the validation and the reports), timed against the
// recipe's lab time. The aim is at least 1000× faster than lab time, so CI can afford many runs.
#include <benchmark/benchmark.h>

#include <cstdlib>
#include <filesystem>
#include <string>

#include "hb/sequencer/recipe.hpp"

namespace {

void BM_PaperRecipeWholeRun(benchmark::State& state) {
  const std::string recipe = std::string(HB_SOURCE_DIR) + "/recipes/hmr2300-paper.json";
  const double lab_time_s = hb::sequencer::load_recipe_file(recipe).estimated_lab_time_s();
  const auto dir = std::filesystem::temp_directory_path() / "hb-bench-paper-run";
  std::filesystem::remove_all(dir);
  std::filesystem::create_directories(dir);
  const std::string cmd = "cd '" + dir.string() + "' && rm -rf bench.db* reports && '" +
                          HB_BENCH_EXE + "' run '" + recipe + "' --quiet > /dev/null 2>&1";
  for (auto _ : state) {
    if (std::system(cmd.c_str()) != 0) {
      state.SkipWithError("bench run failed");
      break;
    }
  }
  state.counters["lab_time_s"] = lab_time_s;
  // Lab seconds per wall second, from the mean wall time per run.
  state.counters["speedup"] = benchmark::Counter(
      lab_time_s * static_cast<double>(state.iterations()), benchmark::Counter::kIsRate);
  std::filesystem::remove_all(dir);
}
BENCHMARK(BM_PaperRecipeWholeRun)->Unit(benchmark::kMillisecond)->UseRealTime()->MinTime(3.0);

}  // namespace

BENCHMARK_MAIN();
