// The main job on the virtual clock: `bench run recipes/hmr2300-paper.json --db X.db
// --report-dir DIR --yes --quiet` as a user runs it (a fresh database, the run, the fits, the
// validation and the report in every format), timed against the recipe's lab time. The aim
// is at least 15 000× faster than lab time (docs/simulation.md), so CI and a station's
// simulated bench can afford many runs. HB_BENCH=path times another build of the program
// (an older one, for a before and after).
#include <benchmark/benchmark.h>
#include <fcntl.h>
#include <spawn.h>
#include <sys/wait.h>

#include <cstdlib>
#include <filesystem>
#include <string>
#include <vector>

#include "hb/app/configuration.hpp"
#include "hb/app/instrument_factory.hpp"
#include "hb/report/formats.hpp"
#include "hb/sequencer/recipe.hpp"

extern char** environ;

namespace {

namespace fs = std::filesystem;

// The program itself, not a shell around it: the time is the run's.
int run_bench(const std::vector<std::string>& args) {
  std::vector<char*> argv;
  for (const auto& a : args) argv.push_back(const_cast<char*>(a.c_str()));
  argv.push_back(nullptr);
  posix_spawn_file_actions_t actions;
  posix_spawn_file_actions_init(&actions);
  posix_spawn_file_actions_addopen(&actions, 1, "/dev/null", O_WRONLY, 0);
  posix_spawn_file_actions_addopen(&actions, 2, "/dev/null", O_WRONLY, 0);
  pid_t pid = 0;
  const int rc = posix_spawn(&pid, argv[0], &actions, nullptr, argv.data(), environ);
  posix_spawn_file_actions_destroy(&actions);
  if (rc != 0) return -1;
  int status = 0;
  if (waitpid(pid, &status, 0) != pid) return -1;
  return WIFEXITED(status) ? WEXITSTATUS(status) : -1;
}

// Every format of the report was written, once.
bool every_format_written(const fs::path& reports) {
  std::size_t files = 0;
  for (const auto& format : hb::report::formats()) {
    std::size_t found = 0;
    for (const auto& e : fs::recursive_directory_iterator(reports))
      found += e.path().extension() == "." + std::string(format.extension);
    if (found != 1) return false;
    files += found;
  }
  return files == hb::report::formats().size();
}

void BM_PaperRecipeWholeRun(benchmark::State& state) {
  const std::string recipe = std::string(HB_SOURCE_DIR) + "/recipes/hmr2300-paper.json";
  // As `bench check` gives it for the default (simulated) bench.
  const double lab_time_s = hb::sequencer::load_recipe_file(recipe).estimated_lab_time_s(
      hb::app::instrument_timing(hb::app::load_configuration(std::nullopt)));
  const fs::path dir = fs::temp_directory_path() / "hb-bench-paper-run";
  const fs::path db = dir / "bench.db", reports = dir / "reports";
  fs::remove_all(dir);
  fs::create_directories(dir);
  const char* other = std::getenv("HB_BENCH");
  const std::string exe = other && *other ? other : HB_BENCH_EXE;
  const std::vector<std::string> args{exe,         "run",          recipe,           "--db",
                                      db.string(), "--report-dir", reports.string(), "--yes",
                                      "--quiet"};
  for (auto _ : state) {
    state.PauseTiming();
    // A fresh database and report folder for every run, outside the time.
    for (const char* suffix : {"", "-wal", "-shm"}) fs::remove(db.string() + suffix);
    fs::remove_all(reports);
    state.ResumeTiming();
    if (run_bench(args) != 0) {
      state.SkipWithError("bench run failed");
      break;
    }
    state.PauseTiming();
    const bool written = every_format_written(reports);
    state.ResumeTiming();
    if (!written) {
      state.SkipWithError("the run did not write its report in every format");
      break;
    }
  }
  state.counters["lab_time_s"] = lab_time_s;
  // Lab seconds per wall second, from the mean wall time per run.
  state.counters["speedup"] = benchmark::Counter(
      lab_time_s * static_cast<double>(state.iterations()), benchmark::Counter::kIsRate);
  fs::remove_all(dir);
}
BENCHMARK(BM_PaperRecipeWholeRun)->Unit(benchmark::kMillisecond)->UseRealTime()->MinTime(3.0);

}  // namespace

BENCHMARK_MAIN();
