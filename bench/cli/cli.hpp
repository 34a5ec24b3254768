#pragma once
// The `bench` command line: one function per command adds its subcommand and what it does.
// Each command returns the process exit status.
#include <functional>
#include <optional>
#include <string>
#include <vector>

#include <CLI/CLI.hpp>

#include "hb/app/session.hpp"

namespace hb::cli {

// Exit statuses: what a script or a CI job can rely on.
enum ExitCode : int {
  kPassed = 0,
  kValidationFailed = 1,
  kBadInput = 2,
  kFault = 3,
  kSaturated = 4  // the sensor clipped on zero-field or fit dwells: no complete calibration
};

// The command line itself is wrong (a missing option, two that exclude each other).
class UsageError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

struct Command {
  CLI::App* app;
  std::function<int()> run;
};
using Commands = std::vector<Command>;

void add_run_commands(CLI::App& app, Commands& commands);      // run, resume, check, fit
void add_store_commands(CLI::App& app, Commands& commands);    // runs, show, report, correct
void add_sim_command(CLI::App& app, Commands& commands);       // sim
void add_safe_command(CLI::App& app, Commands& commands);      // safe, calibrate-coils, trace
void add_serve_command(CLI::App& app, Commands& commands);     // serve
void add_sync_command(CLI::App& app, Commands& commands);      // sync
void add_quality_commands(CLI::App& app, Commands& commands);  // approve, chart, interval, compare

// `bench run` and `bench check` of a coil-system recipe (cmd_cage.cpp).
struct CoilRecipeArgs {
  std::string recipe;
  std::optional<std::string> config;
  std::string db;
  std::optional<std::string> coil;
  std::string operator_name;
  std::optional<unsigned long long> seed;
  std::string report_dir;
  double sim_speed = 0.0;
};
int run_coil_system(const CoilRecipeArgs& a);
int check_coil_system(const std::string& recipe, const std::optional<std::string>& config);

// --db FILE, read from $BENCH_DB when not given, ./bench.db otherwise.
CLI::Option* add_db_option(CLI::App& command, std::string& db);

// The exit status of a finished run.
int exit_status(app::Verdict verdict);

// Ctrl-C, SIGTERM and SIGHUP ask for a safe stop (the first one; later ones only say that it
// is under way: the safe state is never skipped). SIGPIPE is ignored so a closed output pipe
// cannot end the process mid-run.
void install_stop_handlers();
const std::atomic<bool>& stop_requested();

// Lines for the technician on stderr: interrupted runs found at start-up, and the like.
void notice(const std::string& line);

}  // namespace hb::cli
