// Hostile and large input, where it enters: the JSON reader on deep nesting, `bench check` on
// a deeply nested recipe, and `bench correct` on a CSV of a million readings, each with its
// time and, for the program, its peak memory (the child's maximum resident set).
//
// The reader's cost must grow linearly with the depth it reads (BM_JsonDeepAccepted: the same
// ns per level at 20 000, 30 000 and 200 000 levels, with the depth limit lifted), and a
// document deeper than the limit costs what its first 64 levels cost (BM_JsonDeepRefused).
// `bench correct` must take the memory of a row whatever the length of the file.
//
//   build/bin/bench_input                                  # everything, 1 M rows
//   HB_CORRECT_ROWS=10000 build/bin/bench_input            # a quick look
//   HB_BENCH=/path/to/old/bench build/bin/bench_input --benchmark_filter=Cli   # before/after
#include <benchmark/benchmark.h>
#include <fcntl.h>
#include <spawn.h>
#include <sys/resource.h>
#include <sys/wait.h>

#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <random>
#include <string>
#include <vector>

#include "hb/common/json_reader.hpp"

extern char** environ;

namespace {

namespace fs = std::filesystem;

std::string bench_exe() {
  const char* other = std::getenv("HB_BENCH");
  return other && *other ? other : HB_BENCH_EXE;
}

struct Child {
  int exit_code = -1;
  double peak_rss_MB = 0.0;
};

// The program itself, not a shell around it; its output to /dev/null.
Child run(const std::vector<std::string>& args) {
  std::vector<char*> argv;
  for (const auto& a : args) argv.push_back(const_cast<char*>(a.c_str()));
  argv.push_back(nullptr);
  posix_spawn_file_actions_t actions;
  posix_spawn_file_actions_init(&actions);
  posix_spawn_file_actions_addopen(&actions, 1, "/dev/null", O_WRONLY, 0);
  posix_spawn_file_actions_addopen(&actions, 2, "/dev/null", O_WRONLY, 0);
  pid_t pid = 0;
  Child c;
  const int rc = posix_spawn(&pid, argv[0], &actions, nullptr, argv.data(), environ);
  posix_spawn_file_actions_destroy(&actions);
  if (rc != 0) return c;
  int status = 0;
  rusage usage{};
  if (wait4(pid, &status, 0, &usage) != pid) return c;
  c.exit_code = WIFEXITED(status) ? WEXITSTATUS(status) : -1;
  c.peak_rss_MB = static_cast<double>(usage.ru_maxrss) / 1024.0;  // kB on Linux
  return c;
}

std::string nested(std::size_t depth) {
  return R"({"x":)" + std::string(depth, '[') + std::string(depth, ']') + "}";
}

void BM_JsonDeepRefused(benchmark::State& state) {
  const std::string text = nested(static_cast<std::size_t>(state.range(0)));
  for (auto _ : state) {
    try {
      benchmark::DoNotOptimize(hb::common::parse_json(text, "deep.json"));
      state.SkipWithError("accepted");
      break;
    } catch (const hb::common::JsonError&) {
    }
  }
}
BENCHMARK(BM_JsonDeepRefused)
    ->Arg(20'000)
    ->Arg(30'000)
    ->Arg(200'000)
    ->Unit(benchmark::kMicrosecond);

void BM_JsonDeepAccepted(benchmark::State& state) {
  const auto depth = static_cast<std::size_t>(state.range(0));
  const std::string text = nested(depth);
  hb::common::JsonLimits limits;
  limits.max_depth = depth + 1;
  for (auto _ : state) benchmark::DoNotOptimize(hb::common::parse_json(text, "deep.json", limits));
  // Constant across depths when parsing is linear.
  state.counters["ns_per_level"] =
      benchmark::Counter(static_cast<double>(state.iterations() * depth),
                         benchmark::Counter::kIsRate | benchmark::Counter::kInvert);
}
BENCHMARK(BM_JsonDeepAccepted)
    ->Arg(20'000)
    ->Arg(30'000)
    ->Arg(200'000)
    ->Unit(benchmark::kMillisecond);

// `bench check` on quick.json with a nested array added: the refusal, as a user meets it.
void BM_CheckDeepRecipeCli(benchmark::State& state) {
  const fs::path dir = fs::temp_directory_path() / "hb-bench-input-check";
  fs::create_directories(dir);
  std::ifstream in(std::string(HB_SOURCE_DIR) + "/recipes/quick.json");
  const auto doc = nlohmann::json::parse(in);
  std::string text = doc.dump();
  text.pop_back();  // its closing brace
  const auto depth = static_cast<std::size_t>(state.range(0));
  text += R"(,"x":)" + std::string(depth, '[') + std::string(depth, ']') + "}";
  const fs::path file = dir / "deep.json";
  std::ofstream(file) << text;
  Child c;
  for (auto _ : state) {
    c = run({bench_exe(), "check", file.string()});
    if (c.exit_code != 2) {
      state.SkipWithError("bench check did not refuse it");
      break;
    }
  }
  state.counters["peak_rss_MB"] = c.peak_rss_MB;
  fs::remove_all(dir);
}
BENCHMARK(BM_CheckDeepRecipeCli)
    ->Arg(20'000)
    ->Arg(30'000)
    ->Unit(benchmark::kMillisecond)
    ->UseRealTime();

// A million readings within the HMR2300's range, a row number passed through, and a calibration
// document with a budget: the paper recipe's report, made once by `bench run`.
class CorrectFiles {
 public:
  explicit CorrectFiles(std::size_t rows) : dir_(fs::temp_directory_path() / "hb-bench-input") {
    fs::remove_all(dir_);
    fs::create_directories(dir_);
    std::ofstream csv(readings());
    csv << "row,x_nT,y_nT,z_nT\n";
    std::mt19937_64 rng(1);
    std::uniform_real_distribution<double> field(-50'000.0, 50'000.0);
    char line[96];
    for (std::size_t i = 0; i < rows; ++i) {
      std::snprintf(line, sizeof line, "%zu,%.1f,%.1f,%.1f\n", i, field(rng), field(rng),
                    field(rng));
      csv << line;
    }
    const Child made =
        run({bench_exe(), "run", std::string(HB_SOURCE_DIR) + "/recipes/hmr2300-paper.json", "--db",
             (dir_ / "bench.db").string(), "--report-dir", (dir_ / "reports").string(), "--yes",
             "--quiet"});
    for (const auto& e : fs::recursive_directory_iterator(dir_ / "reports"))
      if (e.path().extension() == ".json") calibration_ = e.path().string();
    ok_ = made.exit_code == 0 && !calibration_.empty();
  }
  ~CorrectFiles() { fs::remove_all(dir_); }
  bool ok() const { return ok_; }
  std::string readings() const { return (dir_ / "readings.csv").string(); }
  std::string out() const { return (dir_ / "corrected.csv").string(); }
  const std::string& calibration() const { return calibration_; }

 private:
  fs::path dir_;
  std::string calibration_;
  bool ok_ = false;
};

std::size_t correct_rows() {
  const char* n = std::getenv("HB_CORRECT_ROWS");
  return n && *n ? std::strtoull(n, nullptr, 10) : 1'000'000;
}

void BM_CorrectCli(benchmark::State& state) {
  const std::size_t rows = correct_rows();
  const CorrectFiles files(rows);
  if (!files.ok()) {
    state.SkipWithError("could not make the calibration document");
    return;
  }
  std::vector<std::string> args{bench_exe(), "correct",        "--calibration", files.calibration(),
                                "--in",      files.readings(), "--out",         files.out()};
  if (state.range(0) == 1) args.emplace_back("--with-uncertainty");
  Child c;
  for (auto _ : state) {
    c = run(args);
    if (c.exit_code != 0) {
      state.SkipWithError("bench correct failed");
      break;
    }
  }
  state.counters["rows"] = static_cast<double>(rows);
  state.counters["rows_per_s"] = benchmark::Counter(static_cast<double>(state.iterations() * rows),
                                                    benchmark::Counter::kIsRate);
  state.counters["peak_rss_MB"] = c.peak_rss_MB;
}
BENCHMARK(BM_CorrectCli)
    ->ArgName("with_uncertainty")
    ->Arg(0)
    ->Arg(1)
    ->Unit(benchmark::kSecond)
    ->UseRealTime()
    ->Iterations(1);

}  // namespace

BENCHMARK_MAIN();
