#pragma once
// A run from recipe to stored, fitted, validated and reported run: what `bench run`,
// `bench resume`, `bench fit` and the station share. The caller supplies the people's side
// (RunHooks): what they see, how prompts are answered, when a safe stop is asked for.
#include <atomic>
#include <cstdint>
#include <functional>
#include <iosfwd>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "hb/bench/config.hpp"
#include "hb/bench/instrument_factory.hpp"
#include "hb/db/store.hpp"
#include "hb/sequencer/plan.hpp"
#include "hb/sequencer/run.hpp"

namespace hb::bench {

// Opens (or creates) the store, then marks the runs whose process died as interrupted, telling
// `notice` about each. A file that cannot be a bench database (no such folder, not SQLite, a
// newer schema) is an InputError naming the file.
db::Store open_store(const std::string& path,
                     const std::function<void(const std::string&)>& notice = {});
// The same for a database that must already exist (NotFoundError otherwise).
db::Store open_existing_store(const std::string& path,
                              const std::function<void(const std::string&)>& notice = {});

// A store to read runs from, named as the command line names it: a bench's SQLite file
// (which must exist) or the fleet's central store (postgresql://…, docs/fleet.md). Listings,
// reports, exports and corrections read through this.
std::unique_ptr<db::RunReader> open_reader(
    const std::string& name, const std::function<void(const std::string&)>& notice = {});

// A recipe loaded for running: its plan and its exact text, stored with its SHA-256.
struct RecipeFile {
  std::string path;
  std::string text;
  sequencer::Plan plan;
};
RecipeFile load_recipe(const std::string& path);  // InputError

// Models to fit on a completed run: the recipe's, then the ones it compares.
std::vector<std::string> analysis_models(const sequencer::Plan& plan);

struct RunHooks {
  sequencer::RunObserver* live = nullptr;  // every step, sample and event, once stored
  // A prompt: the answer, who gave it and when are recorded; not `proceed`: declined (abort).
  std::function<sequencer::PromptAnswer(const std::string& message)> ask;
  bool assume_yes = false;                      // answer prompts (unattended runs)
  const std::atomic<bool>* stop = nullptr;      // a safe stop was asked for
  std::function<std::string()> stop_reason;     // why, for the run's reason (default: a signal)
  std::ostream* out = nullptr;                  // results: the table, the reports
  std::ostream* err = nullptr;                  // what happened: start, end, faults
  std::function<void(int64_t run_id)> started;  // the run row exists
  std::function<void()> measured;  // the instruments are done (and safe); analysis follows
  // The run's row is final (its status no longer running, its lease released): the
  // continuous sync to the central store hangs here. Must not throw.
  std::function<void(int64_t run_id)> finished;
};

enum class Verdict { passed, validation_failed, not_completed };

struct RunEnd {
  int64_t run_id = 0;
  std::string status;  // completed | failed | aborted
  std::string reason;
  Verdict verdict = Verdict::not_completed;
  std::optional<std::string> report_base;  // the reports written, without the extension
};

struct NewRun {
  BenchConfig config;
  InstrumentOptions instruments;
  std::optional<std::string> serial;  // else the sensor's own
  std::string operator_name;
  std::string customer;
  std::string db_path;
  std::string report_dir;  // empty: no report files
};

// What can be refused without opening anything: the bench configuration and options, and
// whether the bench can do what the recipe asks (a recipe that power-cycles needs a switch).
// InputError. A caller may call it before it opens the store; run_recipe calls it again.
void check_new_run(const RecipeFile& recipe, const NewRun& run);

// Everything refusable is refused before an instrument moves or a run is stored (InputError;
// BenchBusyError while another holds the bench's lease, hb/bench/bench_lease.hpp, which the
// run holds until its instruments are closed); instruments that cannot be reached throw
// instruments::InstrumentError, nothing stored.
RunEnd run_recipe(db::Store& store, const RecipeFile& recipe, const NewRun& run,
                  const RunHooks& hooks);

struct Resumption {
  int64_t run_id = 0;
  std::optional<BenchConfig> config;  // instead of the stored one
  std::string db_path;
  std::string report_dir;
  double sim_speed = 0.0;
};

// Continues an interrupted run on its stored recipe and configuration, from the start of the
// power session of its first step not completed. InputError for any other run.
RunEnd resume_run(db::Store& store, const Resumption& resumption, const RunHooks& hooks);

struct AnalysisEnd {
  bool fitted = false;  // false: a model could not be fitted (an event says why)
  Verdict verdict = Verdict::validation_failed;
  std::optional<std::string> report_base;
};

// Fits, validates and stores the models of a completed run, prints the validation table
// (hooks.out) and writes the reports into `report_dir` (unless empty).
AnalysisEnd analyse_and_report(db::Store& store, int64_t run_id,
                               const std::vector<std::string>& models,
                               const std::string& report_dir, const RunHooks& hooks);

// A finished run's certificate (a completed calibration gets one, once) and its report files
// in `report_dir` (none when empty). A failure is recorded as the run's `report_failed` event
// and changes nothing else; returns the reports' path without the extension.
std::optional<std::string> publish(db::Store& store, int64_t run_id, const std::string& report_dir,
                                   const RunHooks& hooks);

}  // namespace hb::bench
