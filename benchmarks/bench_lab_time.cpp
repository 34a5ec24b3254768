// The honest clock: the lab time `bench check --json` plans for a recipe against what a
// real-time `bench run` of it takes, with the real drivers against `bench sim`, for
// recipes/quick.json and a copy of it in the binary format at 20 Hz. Prints planned, taken and
// the error (the promise: within 5 %), and where the run's time went by step.
//
//   bench_lab_time [--repeat N]
#include <fcntl.h>
#include <signal.h>
#include <spawn.h>
#include <sqlite3.h>
#include <sys/wait.h>
#include <unistd.h>

#include <chrono>
#include <cmath>
#include <cstdio>
#include <ctime>
#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <random>
#include <sstream>
#include <stdexcept>
#include <string>
#include <vector>

#include "hb/app/configuration.hpp"
#include "hb/app/instrument_factory.hpp"
#include "hb/sequencer/recipe.hpp"

extern char** environ;

namespace {

namespace fs = std::filesystem;
using nlohmann::json;

std::string slurp(const fs::path& p) {
  std::ifstream in(p);
  std::ostringstream os;
  os << in.rdbuf();
  return os.str();
}

int run(const fs::path& dir, const std::string& cmd) {
  const std::string full = "cd '" + dir.string() + "' && " + cmd;
  const int status = std::system(full.c_str());
  return WIFEXITED(status) ? WEXITSTATUS(status) : -1;
}

// `bench sim` in its own process; its "ready coil=URI ..." line, and SIGTERM at the end.
class Simulator {
 public:
  explicit Simulator(const fs::path& dir) : link_((dir / "pty").string()) {
    int fds[2];
    if (pipe(fds) != 0) throw std::runtime_error("pipe");
    posix_spawn_file_actions_t a;
    posix_spawn_file_actions_init(&a);
    posix_spawn_file_actions_adddup2(&a, fds[1], 1);
    posix_spawn_file_actions_addclose(&a, fds[0]);
    std::vector<std::string> args = {HB_BENCH_EXE,     "sim", "--coil-listen", "127.0.0.1:0",
                                     "--hmr2300-link", link_};
    std::vector<char*> argv;
    for (auto& s : args) argv.push_back(s.data());
    argv.push_back(nullptr);
    if (posix_spawn(&pid_, HB_BENCH_EXE, &a, nullptr, argv.data(), environ) != 0)
      throw std::runtime_error("spawn bench sim");
    posix_spawn_file_actions_destroy(&a);
    close(fds[1]);
    std::string line;
    char c;
    while (read(fds[0], &c, 1) == 1 && c != '\n') line += c;
    close(fds[0]);
    const auto p = line.find("coil=");
    if (p == std::string::npos) throw std::runtime_error("bench sim: " + line);
    coil_ = line.substr(p + 5, line.find(' ', p) - p - 5);
  }
  ~Simulator() {
    kill(pid_, SIGTERM);
    waitpid(pid_, nullptr, 0);
  }
  std::string config() const {
    return json{{"coil", coil_},
                {"magnetometer", "hmr2300://" + link_ + "?baud=9600&id=00"},
                {"power", "coil-relay"}}
        .dump();
  }

 private:
  pid_t pid_ = -1;
  std::string link_, coil_;
};

// Seconds between two of the store's ISO 8601 UTC times.
double seconds(const std::string& a, const std::string& b) {
  auto parse = [](const std::string& t) {
    std::tm tm{};
    strptime(t.c_str(), "%Y-%m-%dT%H:%M:%S", &tm);
    const double ms = std::stod(t.substr(20, 3));
    return static_cast<double>(timegm(&tm)) + ms / 1000.0;
  };
  return parse(b) - parse(a);
}

struct Row {
  int idx;
  std::string label, started, ended;
};

std::vector<Row> steps(const fs::path& db, std::string& run_start, std::string& run_end) {
  sqlite3* h = nullptr;
  sqlite3_open_v2(db.c_str(), &h, SQLITE_OPEN_READONLY, nullptr);
  std::vector<Row> rows;
  sqlite3_stmt* st = nullptr;
  sqlite3_prepare_v2(h, "SELECT idx, label, started_at, ended_at FROM steps ORDER BY idx", -1, &st,
                     nullptr);
  while (sqlite3_step(st) == SQLITE_ROW)
    rows.push_back({sqlite3_column_int(st, 0),
                    reinterpret_cast<const char*>(sqlite3_column_text(st, 1)),
                    reinterpret_cast<const char*>(sqlite3_column_text(st, 2)),
                    reinterpret_cast<const char*>(sqlite3_column_text(st, 3))});
  sqlite3_finalize(st);
  sqlite3_prepare_v2(h, "SELECT started_at, ended_at FROM runs WHERE id = 1", -1, &st, nullptr);
  if (sqlite3_step(st) == SQLITE_ROW) {
    run_start = reinterpret_cast<const char*>(sqlite3_column_text(st, 0));
    run_end = reinterpret_cast<const char*>(sqlite3_column_text(st, 1));
  }
  sqlite3_finalize(st);
  sqlite3_close(h);
  return rows;
}

}  // namespace

int main(int argc, char** argv) {
  int repeat = 1;
  if (argc == 3 && std::string(argv[1]) == "--repeat") repeat = std::stoi(argv[2]);
  std::random_device rd;
  const fs::path dir = fs::temp_directory_path() / ("hb-labtime-" + std::to_string(rd()));
  fs::create_directories(dir);
  const std::string exe = HB_BENCH_EXE;
  json quick = json::parse(slurp(std::string(HB_SOURCE_DIR) + "/recipes/quick.json"));
  std::ofstream(dir / "quick.json") << quick.dump(2);
  quick["sensor"]["format"] = "binary";
  quick["sensor"]["rate_hz"] = 20;
  std::ofstream(dir / "quick-binary.json") << quick.dump(2);

  std::printf("%-18s %10s %10s %8s\n", "recipe", "planned_s", "taken_s", "error");
  for (int r = 0; r < repeat; ++r)
    for (const std::string recipe : {"quick.json", "quick-binary.json"}) {
      // A fresh simulator per run, as a technician's bench sim would be.
      std::string config;
      double planned = 0.0, taken = 0.0;
      int code = 0;
      {
        const Simulator sim(dir);
        config = sim.config();
        std::ofstream(dir / "bench.json") << config;
        run(dir, exe + " check --json --config bench.json " + recipe + " > plan.json");
        planned = json::parse(slurp(dir / "plan.json"))["lab_time_s"].get<double>();
        fs::remove(dir / "run.db");
        const auto t0 = std::chrono::steady_clock::now();
        code = run(dir, exe + " run " + recipe +
                            " --config bench.json --db run.db --report-dir reports --quiet > "
                            "run.out 2> run.err");
        taken = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
      }
      if (code != 0) {
        std::fprintf(stderr, "%s: bench run exited %d: %s\n", recipe.c_str(), code,
                     slurp(dir / "run.err").c_str());
        return 1;
      }
      std::printf("%-18s %10.1f %10.1f %+7.1f%%\n", recipe.c_str(), planned, taken,
                  100.0 * (planned - taken) / taken);
      if (r == 0) {
        // Where the time went, against the plan's parts.
        hb::app::Configuration c =
            hb::app::configuration_from_json(json::parse(config), "bench.json");
        const auto plan = hb::sequencer::load_recipe_file((dir / recipe).string());
        const auto e = hb::sequencer::estimate_lab_time(plan, hb::app::instrument_timing(c));
        std::string start, end;
        const auto rows = steps(dir / "run.db", start, end);
        std::string before = start;
        std::printf("  %-44s %8s %8s\n", "part", "planned", "taken");
        std::printf("  %-44s %8.2f %8s\n", "start (sensor configured)", e.start_s, "");
        for (const auto& row : rows) {
          // A dwell's step starts once settled: its settle is the gap since the last step.
          std::printf("  %-44s %8.2f %8.2f\n", row.label.c_str(), e.steps_s[row.idx],
                      seconds(before, row.ended));
          before = row.ended;
        }
        std::printf("  %-44s %8.2f %8.2f\n", "safe end", e.end_s, seconds(before, end));
        std::printf("  %-44s %8.2f %8.2f\n", "run row (start to end)", e.total_s(),
                    seconds(start, end));
      }
    }
  fs::remove_all(dir);
  return 0;
}
