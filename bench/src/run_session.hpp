#pragma once
// What `bench run` and `bench resume` share: the stop signals, running a plan on the bench
// while storing it, ending the run row, and the analysis of a completed run.
#include <cstddef>
#include <cstdint>
#include <string>
#include <vector>

#include "bench_setup.hpp"
#include "hb/db/store.hpp"
#include "hb/sequencer/plan.hpp"

namespace hb::bench {

// SIGINT, SIGTERM and SIGHUP ask for a safe stop (the first one; later ones only say that it
// is under way: the safe state is never skipped). SIGPIPE is ignored so a closed output pipe
// cannot end the process mid-run.
void install_stop_handlers();

std::string now_iso();

// Opens (or creates) the store, then marks the runs whose process died as interrupted,
// telling the user on stderr: every command that opens a database goes through here. A file
// that cannot be a bench database (no such folder, not SQLite, a newer schema) is bad input:
// UsageError naming the file.
db::Store open_store(const std::string& path);

// Models to fit on a completed run: the recipe's, then the ones it compares.
std::vector<std::string> analysis_models(const sequencer::Plan& plan);

// Fits, validates, stores, prints the validation table and writes the reports (unless
// `report_dir` is empty). Returns the exit status: 0 passed, 1 validation or fit failed.
int analyse_and_report(db::Store& store, int64_t run_id, const std::vector<std::string>& models,
                       const std::string& report_dir);

struct Execution {
  db::Store& store;
  int64_t run_id;
  db::RunLease& lease;
  const sequencer::Plan& plan;
  BenchInstruments& bench;
  std::string db_path;
  std::string report_dir;
  std::size_t first_step = 0;  // the resume point
  bool yes = false;
  bool quiet = false;
  double sim_speed = 0.0;  // Recorder pacing, 0 = as fast as possible
};

// Runs the plan from `first_step`, then ends the run row: on completion after the analysis
// (so a crash during it leaves the run to be resumed, not a completed run without a fit),
// otherwise with the outcome and its reason. Releases the lease once the row is final.
// Returns the exit status (0, 1, or 3 for a fault or an abort).
int execute(Execution& e);

// `--sim-speed`: refused (UsageError) unless positive and the bench is the simulated one.
void check_sim_speed(double sim_speed, bool all_simulated);

}  // namespace hb::bench
