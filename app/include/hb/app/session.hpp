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
#include <stdexcept>
#include <string>
#include <vector>

#include "hb/analysis/analyse.hpp"
#include "hb/app/configuration.hpp"
#include "hb/app/instrument_factory.hpp"
#include "hb/db/store.hpp"
#include "hb/sequencer/plan.hpp"
#include "hb/sequencer/run.hpp"

namespace hb::app {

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

// The same as a reader, for a front end that only reads: the database at `path`, created
// when it does not exist yet (the station's, which shows an empty history on a new bench).
std::unique_ptr<db::RunReader> open_store_reader(
    const std::string& path, const std::function<void(const std::string&)>& notice = {});
// One more connection to a bench database this process has opened already with one of the
// above (its dead runs dealt with there), for another thread: a store serves one thread.
std::unique_ptr<db::RunReader> open_another_reader(const std::string& path);

// A recipe loaded for running: its plan and its exact text, stored with its SHA-256.
struct RecipeFile {
  std::string path;
  std::string text;
  sequencer::Plan plan;
};
RecipeFile load_recipe(const std::string& path);  // InputError

// What a run of the plan on the station tells its analysis: the recipe's model and the ones it
// compares, its estimator, the station's Type-B terms with the reference's age on `date_iso`
// (the run's start). Stored when the run starts.
analysis::AnalysisInputs analysis_inputs(const sequencer::Plan& plan,
                                         const analysis::StationProfile& station,
                                         const std::string& date_iso);
// The inputs a run stored when it started; for a run recorded before they were stored, read
// once from its stored recipe and configuration and stored. InputError when they cannot be.
analysis::AnalysisInputs stored_analysis_inputs(db::Store& store, const db::RunRecord& run);

struct RunHooks {
  sequencer::RunObserver* live = nullptr;  // every step, sample and event, once stored
  // A prompt: the answer, who gave it and when are recorded; not `proceed`: declined (abort).
  std::function<sequencer::PromptAnswer(const std::string& message)> ask;
  bool assume_yes = false;                      // answer prompts (unattended runs)
  const std::atomic<bool>* stop = nullptr;      // a safe stop was asked for
  std::function<std::string()> stop_reason;     // why, for the run's reason (default: a signal)
  std::ostream* out = nullptr;                  // results: the table, the reports
  std::size_t text_width = 80;                  // columns no line of the table is wider than
  std::ostream* err = nullptr;                  // what happened: start, end, faults
  std::function<void(int64_t run_id)> started;  // the run row exists
  std::function<void()> measured;  // the instruments are done (and safe); analysis follows
  // The run's row is final (its status no longer running, its lease released): the
  // continuous sync to the central store hangs here. Must not throw.
  std::function<void(int64_t run_id)> finished;
};

// What the exit status follows: passed is a run without validation steps or one whose
// decision is pass or conditional pass; validation_failed a fail or conditional fail.
// saturated: a completed run whose zero-field or fit dwells clipped at the sensor's full scale,
// whatever its fit and validation gave; not a failed validation but a calibration not made.
enum class Verdict { passed, validation_failed, not_completed, saturated };

struct RunEnd {
  int64_t run_id = 0;
  common::RunStatus status = common::RunStatus::running;  // completed, failed or aborted
  std::string reason;
  Verdict verdict = Verdict::not_completed;
  // The recipe model's validation decision (none: not completed, not fitted or no
  // validation steps) and the certificate the run earned.
  std::optional<analysis::Decision> decision;
  std::optional<std::string> certificate;
  std::optional<std::string> report_base;  // the reports written, without the extension
};

struct NewRun {
  Configuration config;
  // Goes ahead while a check standard is out of control (hb/app/quality_gate.hpp): why, and
  // who says so; both are recorded in the run's log.
  std::optional<std::string> accept_out_of_control;
  std::string accepted_by;
  InstrumentOptions instruments;
  std::optional<std::string> serial;  // else the sensor's own
  std::string operator_name;
  std::string customer;
  std::string db_path;
  std::string report_dir;  // empty: no report files
};

// The row of a run about to start, as every kind of run stores it: its recipe (name, text and
// SHA-256), its configuration as a file would say it, the coil system and the magnetometer as
// they identified themselves, the operator, the software, the bench's seed, the start on its
// clock and this process as the owner. The caller adds what is its own (the DUT's serial, the
// purpose, the customer).
db::RunRecord new_run_record(const std::string& recipe_name, const std::string& recipe_text,
                             const Configuration& config, const std::string& operator_name,
                             const InstrumentSet& bench, const instruments::Identity& coil,
                             const instruments::Identity& mag);

// What can be refused without opening anything: the bench configuration and options, and
// whether the bench can do what the recipe asks (a recipe that power-cycles needs a switch).
// InputError. A caller may call it before it opens the store; run_recipe calls it again.
void check_new_run(const RecipeFile& recipe, const NewRun& run);

// Everything refusable is refused before an instrument moves or a run is stored (InputError;
// InstrumentsBusyError while another holds the instrument lease, hb/app/instrument_lease.hpp,
// which the run holds until its instruments are closed); instruments that cannot be reached
// throw instruments::InstrumentError, nothing stored.
RunEnd run_recipe(db::Store& store, const RecipeFile& recipe, const NewRun& run,
                  const RunHooks& hooks);

struct Resumption {
  int64_t run_id = 0;
  std::optional<Configuration> config;  // instead of the stored one
  std::string db_path;
  std::string report_dir;
  double sim_speed = 0.0;
};

// The continuous sync of a run: after the run's row is final, its bench's finished runs go
// to `sync_to` (else the configuration's station.sync_to; neither: no sync). Settles the
// station id (InputError for a bad one) before anything runs.
void set_sync_hook(RunHooks& hooks, db::Store& store, const std::string& db_path,
                   const std::optional<std::string>& sync_to, const Configuration& config);

// Instruments that could not be reached when a run started: what run_recipe_in_database
// throws for run_recipe's instruments::InstrumentError, with its message; nothing was stored.
class InstrumentsUnreachableError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

// run_recipe on the database `run.db_path` (created when it does not exist), with the sync of
// the configuration's station.sync_to: what a front end calls that holds no store of its own.
// `notice` hears of the runs found interrupted when the database opens. The errors are
// run_recipe's, but InstrumentsUnreachableError for instruments that cannot be reached.
RunEnd run_recipe_in_database(const RecipeFile& recipe, const NewRun& run, RunHooks hooks,
                              const std::function<void(const std::string&)>& notice = {});

// Continues an interrupted run on its stored recipe and configuration, from the start of the
// power session of its first step not completed. InputError for any other run.
RunEnd resume_run(db::Store& store, const Resumption& resumption, const RunHooks& hooks);

struct AnalysisEnd {
  bool fitted = false;  // false: a model could not be fitted (an event says why)
  Verdict verdict = Verdict::validation_failed;
  std::optional<analysis::Decision> decision;  // as RunEnd's
  std::optional<std::string> certificate;
  std::optional<std::string> report_base;
};

// Fits, validates and stores the models of a completed run, prints the validation table
// (hooks.out) and writes the reports into `report_dir` (unless empty).
AnalysisEnd analyse_and_report(db::Store& store, int64_t run_id,
                               const analysis::AnalysisInputs& inputs,
                               const std::string& report_dir, const RunHooks& hooks);

// A finished run's certificate (a completed calibration gets one, once) and its report files
// in `report_dir` (none when empty). A failure is recorded as the run's `report_failed` event
// and changes nothing else; returns the reports' path without the extension.
std::optional<std::string> publish(db::Store& store, int64_t run_id, const std::string& report_dir,
                                   const RunHooks& hooks);

}  // namespace hb::app
