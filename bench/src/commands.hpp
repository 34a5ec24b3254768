#pragma once
// One function per `bench` command; each returns the process exit status (errors.hpp).
#include <optional>
#include <string>
#include <vector>

namespace hb::bench {

struct RunArgs {
  std::string recipe;
  std::optional<std::string> config;
  std::string db;
  std::optional<std::string> serial;
  std::string operator_name;
  std::optional<unsigned long long> seed;
  std::optional<std::string> coil, mag, power;
  std::string report_dir = "reports";
  bool yes = false;
  bool quiet = false;
  double sim_speed = 0.0;  // hidden --sim-speed: pace the simulated bench (Recorder)
};
int cmd_run(const RunArgs& a);

struct ResumeArgs {
  long long run = 0;
  std::string db;
  std::optional<std::string> config;  // instead of the stored configuration
  std::string report_dir = "reports";
  bool yes = false;
  bool quiet = false;
  double sim_speed = 0.0;
};
// Continues an interrupted run (product.md "Runs and storage"); exit 2 for any other run.
int cmd_resume(const ResumeArgs& a);
int cmd_check(const std::string& recipe);
int cmd_runs(const std::string& db, const std::optional<std::string>& serial);
int cmd_show(const std::string& db, long long run);

struct ReportArgs {
  std::string db;
  std::optional<std::string> serial;
  std::optional<long long> run;
  std::string format = "md";
  std::optional<std::string> out;
  std::string model;
};
int cmd_report(const ReportArgs& a);

struct CorrectArgs {
  std::optional<std::string> calibration;
  std::optional<std::string> serial;
  std::string db;
  std::string model;
  std::optional<std::string> in, out;
};
int cmd_correct(const CorrectArgs& a);
int cmd_fit(const std::string& db, long long run, const std::vector<std::string>& models);

struct SimArgs {
  std::string coil_listen = "127.0.0.1:1502";
  std::optional<std::string> hmr2300_link;
  std::optional<std::string> config;
  std::optional<unsigned long long> seed;
};
int cmd_sim(const SimArgs& a);

// The database path: --db, else $BENCH_DB, else ./bench.db.
std::string default_db_path();

}  // namespace hb::bench
