#include "hb/app/session.hpp"

#include <unistd.h>

#include <algorithm>
#include <filesystem>
#include <ostream>

#include <fmt/format.h>

#include "hb/analysis/analyse.hpp"
#include "hb/app/central_sync.hpp"
#include "hb/app/certificates.hpp"
#include "hb/app/coil_calibration.hpp"
#include "hb/app/files.hpp"
#include "hb/app/instrument_lease.hpp"
#include "hb/app/quality_gate.hpp"
#include "hb/app/recorder.hpp"
#include "hb/app/report_files.hpp"
#include "hb/calib/types.hpp"
#include "hb/common/errors.hpp"
#include "hb/common/text.hpp"
#include "hb/common/version.hpp"
#include "hb/instruments/sensor_catalog.hpp"
#include "hb/instruments/types.hpp"
#include "hb/report/fonts.hpp"
#include "hb/report/formats.hpp"
#include "hb/report/render_thread.hpp"
#include "hb/report/report.hpp"
#include "hb/sequencer/recipe.hpp"

namespace hb::app {

namespace {

void say(std::ostream* os, const std::string& line) {
  if (os) *os << line << "\n" << std::flush;
}

bool power_cycles(const sequencer::Plan& plan) {
  return std::any_of(plan.steps.begin(), plan.steps.end(),
                     [](const auto& s) { return s.kind == sequencer::StepKind::power_cycle; });
}

struct Execution {
  db::Store& store;
  int64_t run_id;
  db::RunLease& lease;
  const sequencer::Plan& plan;
  const analysis::AnalysisInputs& analysis;
  InstrumentSet& bench;
  sequencer::InstrumentTiming timing;
  std::string db_path;
  std::string report_dir;
  std::size_t first_step = 0;  // the resume point
};

Configuration stored_config(const db::RunRecord& r);

struct Analysed {
  bool fitted = false;  // false: a model could not be fitted (an event says why)
  Verdict verdict = Verdict::validation_failed;
  std::optional<analysis::Decision> decision;
  std::string model;  // the primary one, the first of the inputs
};

// Fits, validates and stores the models of a completed run on its completed dwells.
Analysed analyse(db::Store& store, int64_t run_id, const analysis::AnalysisInputs& inputs,
                 const std::vector<analysis::RecordedDwell>& dwells, const RunHooks& hooks) {
  Analysed a;
  const auto run = store.run(run_id);
  const analysis::Saturation saturation =
      analysis::calibration_saturation(dwells, run ? run->mag_model : std::string());
  if (!saturation.steps.empty()) {
    say(hooks.err, fmt::format("bench: run {}: {}", run_id, saturation.text));
    store.add_event(run_id, common::EventKind::warning, saturation.text, now_iso());
  }
  std::vector<analysis::ModelOutcome> outcomes;
  try {
    outcomes = analysis::analyse_run(store, run_id, inputs, now_iso(), dwells);
  } catch (const calib::CalibError& e) {
    // A fit that fails because the clipped dwells were left out says so first.
    const std::string why =
        saturation.steps.empty() ? e.what() : saturation.text + "; then " + e.what();
    say(hooks.err, fmt::format("bench: run {}: the fit failed: {}", run_id, e.what()));
    store.add_event(run_id, common::EventKind::fit_failed, why, now_iso());
    if (!saturation.steps.empty()) a.verdict = Verdict::saturated;
    return a;
  }
  a.fitted = true;
  const auto& primary = outcomes.front();
  a.model = calib::to_string(primary.model);
  a.decision = primary.decision;
  a.verdict =
      !a.decision || analysis::conforms(*a.decision) ? Verdict::passed : Verdict::validation_failed;
  if (!saturation.steps.empty()) a.verdict = Verdict::saturated;
  return a;
}

// A calibration of a serial that is not a check standard passes the quality gate: refused
// while a check standard is out of control, unless accepted with a reason. Returns what the
// run's log is to say: the acceptance, and check standards that are overdue.
std::vector<std::string> pass_quality_gate(db::Store& store, const NewRun& run,
                                           const sequencer::Plan& plan, const std::string& serial) {
  const auto& station = run.config.station;
  if (plan.purpose != "calibration" || station.check_standards.empty()) return {};
  if (std::find(station.check_standards.begin(), station.check_standards.end(), serial) !=
      station.check_standards.end())
    return {};
  const GateState gate = gate_state(store, station, now_iso());
  std::vector<std::string> notes;
  if (!gate.open()) {
    std::string what;
    for (const auto& o : gate.out_of_control) what += (what.empty() ? "" : "; ") + describe(o);
    if (!run.accept_out_of_control)
      throw OutOfControlError(what +
                              ". Calibrations wait until it is back in control; "
                              "--accept-out-of-control REASON goes ahead regardless, on record");
    notes.push_back(fmt::format("accepted by {}: {} (while {})",
                                run.accepted_by.empty() ? "-" : run.accepted_by,
                                *run.accept_out_of_control, what));
  }
  for (const auto& o : gate.overdue) notes.push_back("overdue: " + o);
  return notes;
}

// publish(), building the report once for the files and, with `table`, the validation table
// on hooks.out; from the run's completed dwells when the caller has read them.
std::optional<std::string> publish_report(db::Store& store, int64_t run_id,
                                          const std::string& report_dir, const RunHooks& hooks,
                                          const std::vector<analysis::RecordedDwell>* dwells,
                                          bool table, report::RenderThread* ahead = nullptr) {
  try {
    certify_run(store, run_id, now_iso());
    table = table && hooks.out != nullptr;
    if (report_dir.empty() && !table) return std::nullopt;
    const report::Report report = dwells ? report::build_report(store, run_id, "", *dwells)
                                         : report::build_report(store, run_id, "");
    if (table) *hooks.out << report::render_text(report, hooks.text_width);
    if (report_dir.empty()) return std::nullopt;
    const std::string base = write_report_files(report, report_dir, ahead);
    say(hooks.out, "\nReport for " + report.serial +
                       (report.certificate ? ", certificate " + report.certificate->number : "") +
                       ": " + base + ".pdf (also .html, .md, .json)");
    return base;
  } catch (const std::exception& e) {
    // The run stays what it is; the report can be made again from the store.
    const std::string why = std::string("the report could not be written: ") + e.what();
    store.add_event(run_id, common::EventKind::report_failed, why, now_iso());
    say(hooks.err,
        fmt::format("bench: run {}: {}; `bench report --run {}` writes it", run_id, why, run_id));
    return std::nullopt;
  }
}

// The disk holding the database filled up mid-run: the sequencer has made the bench safe and
// every sample committed so far is kept, so the run is interrupted, not failed, and can be
// resumed once there is room. The row says so if the disk allows the write; otherwise it stays
// `running` without its lease, and the next command that opens the database marks it.
RunEnd end_on_full_disk(Execution& e, const std::string& ended, const RunHooks& hooks) {
  RunEnd end;
  end.run_id = e.run_id;
  end.status = common::RunStatus::interrupted;
  end.reason = "the disk holding the database is full";
  bool marked = true;
  try {
    e.store.finish_run(e.run_id, end.status, end.reason, ended);
  } catch (const db::DbError& err) {
    if (!err.disk_full()) throw;
    marked = false;
  }
  e.lease.release_and_remove();
  say(hooks.err,
      fmt::format("bench: run {} stopped: the disk holding {} is full. The bench was made safe "
                  "(field to zero, output off) and every sample recorded so far is kept; the run "
                  "is {}. Free some space, then `bench resume {} --db {}` continues it from the "
                  "step it stopped in.",
                  e.run_id, e.db_path,
                  marked ? "marked interrupted" : "marked interrupted by the next bench command",
                  e.run_id, e.db_path));
  return end;
}

// Runs the plan from `first_step`, then ends the run row: on completion after the analysis
// (so a crash during it leaves the run to be resumed, not a completed run without a fit),
// otherwise with the outcome and its reason. Releases the lease once the row is final.
RunEnd execute(Execution& e, const RunHooks& hooks) {
  // A run and a resumed one alike: Pango loads the fonts while the run measures, on this
  // thread and on the one that will lay out the PDF beside it.
  std::optional<report::RenderThread> pdf;
  if (!e.report_dir.empty()) {
    report::start_loading_fonts();
    pdf.emplace(*report::find_format("pdf"));
  }
  Recorder recorder(e.store, e.run_id, *e.bench.clock, hooks.live);
  sequencer::RunOptions options;
  options.first_step = e.first_step;
  options.assume_yes = hooks.assume_yes;
  options.stop_requested = hooks.stop;
  options.stop_reason = hooks.stop_reason;
  options.ask = hooks.ask;
  options.timing = e.timing;
  options.chamber_safe_C = e.bench.chamber_safe_C;
  sequencer::RunResult result;
  if (e.first_step < e.plan.steps.size()) {
    const sequencer::Instruments instruments{*e.bench.coil, *e.bench.magnetometer,
                                             e.bench.power.get(), *e.bench.clock,
                                             e.bench.chamber.get()};
    result = sequencer::run_plan(e.plan, instruments, recorder, options);
  }
  try {
    recorder.finish();
  } catch (const db::DbError& err) {
    // The last batch did not fit: it is lost, what was committed before is kept.
    if (!err.disk_full()) throw;
    if (result.outcome == sequencer::RunOutcome::completed) {
      result.outcome = sequencer::RunOutcome::failed;
      result.reason = err.what();
    }
  }
  // Lab time: a simulated run's times follow its virtual clock, as its samples' do.
  const std::string ended = e.bench.clock->wall_time_iso(e.bench.clock->now_s());

  RunEnd end;
  end.run_id = e.run_id;
  if (recorder.disk_full()) return end_on_full_disk(e, ended, hooks);
  if (hooks.measured) hooks.measured();
  if (result.outcome != sequencer::RunOutcome::completed) {
    end.status = sequencer::run_status(result.outcome);
    end.reason = result.reason;
    e.store.finish_run(e.run_id, end.status, result.reason, ended);
    e.lease.release_and_remove();
    say(hooks.err, fmt::format("bench: run {} {}: {}", e.run_id, common::to_string(end.status),
                               result.reason));
    say(hooks.err, fmt::format("bench: {} steps completed; every sample recorded is kept in {}",
                               e.first_step + result.steps_completed, e.db_path));
    if (hooks.finished) hooks.finished(e.run_id);
    return end;
  }
  say(hooks.out, fmt::format("run {} completed: {} valid samples stored in {}\n", e.run_id,
                             e.store.count_samples(e.run_id, true), e.db_path));
  // Read once for the fits and the report.
  const auto dwells = analysis::recorded_dwells(e.store, e.run_id);
  const Analysed analysed = analyse(e.store, e.run_id, e.analysis, dwells, hooks);
  e.store.finish_run(e.run_id, common::RunStatus::completed, "", ended);
  e.lease.release_and_remove();
  if (hooks.finished) hooks.finished(e.run_id);
  end.status = common::RunStatus::completed;
  end.verdict = analysed.verdict;
  end.decision = analysed.decision;
  // After the row is final, so the reports say what the store says: status, end, verdict. One
  // report, for the table on the terminal and every file.
  if (analysed.fitted)
    end.report_base = publish_report(e.store, e.run_id, e.report_dir, hooks, &dwells, true,
                                     pdf ? &*pdf : nullptr);
  if (const auto c = e.store.certificate(e.run_id)) end.certificate = c->number;
  return end;
}

// --- resume ---

// The configuration as run_recipe stored it, read like a configuration file.
Configuration stored_config(const db::RunRecord& r) {
  const std::string where = "run " + std::to_string(r.id) + "'s stored configuration";
  try {
    return configuration_from_json(common::parse_json(r.config_json, where), where);
  } catch (const common::JsonError& e) {
    throw common::InputError(e.what());
  }
}

// A fresh draw for every resumption (splitmix64 of seed and count): the same seed again would
// replay the noise of the run's beginning in its resumed part. The simulated truth (B0, b, A)
// comes from the configuration and stays the same.
uint64_t resumed_seed(uint64_t seed, std::size_t resumption) {
  uint64_t z = seed + 0x9E3779B97F4A7C15ull * (resumption + 1);
  z = (z ^ (z >> 30)) * 0xBF58476D1CE4E5B9ull;
  z = (z ^ (z >> 27)) * 0x94D049BB133111EBull;
  return z ^ (z >> 31);
}

// The step to run again from: the first one not completed, moved back to the start of its
// power session (the last power cycle at or before it, or the run's start). The sensor's
// offset changes at every power-up, and a resumed sensor is in a new power session (a new
// process, often a new power-up), so the steps of a session are redone whole: a zero-field
// session, or a sweep, half from before the crash and half from after would mix two offsets
// and bias the fit. A recipe without power cycles resumes at the first step not completed.
std::size_t resume_point(const sequencer::Plan& plan, std::size_t first_not_completed,
                         bool& backed_up_to_power_cycle) {
  backed_up_to_power_cycle = false;
  if (!power_cycles(plan) || first_not_completed >= plan.steps.size()) return first_not_completed;
  // A soak holds no readings: when a power cycle follows it, the steps of its power session
  // before it are complete and no step after it shares their offset, so the run resumes at
  // the soak, at the plateau it was killed in.
  const std::size_t next = first_not_completed + 1;
  if (plan.steps[first_not_completed].soak &&
      (next == plan.steps.size() || plan.steps[next].kind == sequencer::StepKind::power_cycle))
    return first_not_completed;
  for (std::size_t i = first_not_completed + 1; i-- > 0;) {
    if (plan.steps[i].kind == sequencer::StepKind::power_cycle) {
      backed_up_to_power_cycle = true;
      return i;
    }
  }
  return 0;
}

void check_steps_match(const sequencer::Plan& plan, const std::vector<db::StepRecord>& stored,
                       int64_t run_id) {
  bool same = plan.steps.size() == stored.size();
  for (std::size_t i = 0; same && i < stored.size(); ++i) {
    const auto& p = plan.steps[i];
    const auto& s = stored[i];
    same = s.idx == static_cast<int>(i) && s.kind == sequencer::to_string(p.kind) &&
           s.samples_planned == static_cast<int64_t>(p.samples) && s.field_nT == p.field_nT;
  }
  if (!same)
    throw common::InputError(fmt::format(
        "run {}: its stored steps are not the plan of its stored recipe (a run recorded by "
        "another version of bench?); it cannot be resumed",
        run_id));
}

// The connected sensor must be the recipe's, on a link that carries the recipe's rate: found
// after `identify`, before the run row exists, so a mismatch is refused with nothing stored.
void check_sensor(const sequencer::Plan& plan, const instruments::Identity& sensor, int baud) {
  const auto* wanted = instruments::find_sensor_model(plan.sensor.model);
  const auto* found = instruments::find_sensor_model(sensor.model);
  if (found != wanted)
    throw common::InputError(
        fmt::format("the recipe is for a {} but the magnetometer identifies as {} {}",
                    plan.sensor.model, sensor.model, sensor.serial));
  const int max_rate = wanted->max_rate_sps(plan.sensor.format, baud);
  if (plan.sensor.rate_hz > max_rate)
    throw common::InputError(fmt::format(
        "the recipe asks for {} Hz in {}, but the sensor's link at {} baud carries at most {} Hz "
        "in {} (a faster link: baud={} in the magnetometer URI)",
        plan.sensor.rate_hz, instruments::to_string(plan.sensor.format), baud, max_rate,
        instruments::to_string(plan.sensor.format), wanted->bauds.back()));
}

}  // namespace

namespace {

void interrupt_dead_runs(db::Store& store, const std::string& path,
                         const std::function<void(const std::string&)>& notice) {
  try {
    for (const auto& r : store.interrupt_dead_runs(now_iso()))
      if (notice)
        notice(fmt::format("run {} ({}) was interrupted: {}; `bench resume {}` continues it", r.id,
                           r.dut_serial, r.reason.value_or("process died"), r.id));
  } catch (const db::DbError& e) {
    // A full disk must not keep anyone from reading the runs: the dead ones are marked by the
    // first command that finds room.
    if (!e.disk_full()) throw;
    if (notice)
      notice(path +
             ": the disk is full: runs whose process died are marked interrupted once there is "
             "room");
  }
}

}  // namespace

db::Store open_store(const std::string& path,
                     const std::function<void(const std::string&)>& notice) {
  auto store = [&] {
    try {
      return db::Store::open(path);
    } catch (const db::DbError& e) {
      throw common::InputError(path + ": cannot use it as the bench database: " + e.what());
    }
  }();
  interrupt_dead_runs(store, path, notice);
  return store;
}

db::Store open_existing_store(const std::string& path,
                              const std::function<void(const std::string&)>& notice) {
  if (!std::filesystem::exists(path)) throw common::NotFoundError(path + ": no such database");
  return open_store(path, notice);
}

std::unique_ptr<db::RunReader> open_reader(const std::string& name,
                                           const std::function<void(const std::string&)>& notice) {
  if (is_central_uri(name)) return open_central_reader(name);
  if (!std::filesystem::exists(name)) throw common::NotFoundError(name + ": no such database");
  try {
    auto store = std::make_unique<db::Store>(db::Store::open(name));
    interrupt_dead_runs(*store, name, notice);
    return store;
  } catch (const db::DbError& e) {
    const auto refuse = [&] {
      return common::InputError(name + ": cannot use it as the bench database: " + e.what());
    };
    // Without room for its -shm file or a write, the file is still read, without writing.
    if (!e.disk_full() && !e.io_error()) throw refuse();
    try {
      auto store = std::make_unique<db::Store>(db::Store::open_read_only(name));
      if (notice)
        notice(name + ": cannot write beside it (" + e.detail() +
               "; a full disk?): reading it without writing");
      return store;
    } catch (const db::DbError&) {
      throw refuse();
    }
  }
}

std::unique_ptr<db::RunReader> open_store_reader(
    const std::string& path, const std::function<void(const std::string&)>& notice) {
  return std::make_unique<db::Store>(open_store(path, notice));
}

std::unique_ptr<db::RunReader> open_another_reader(const std::string& path) {
  try {
    return std::make_unique<db::Store>(db::Store::open(path));
  } catch (const db::DbError& e) {
    throw common::InputError(path + ": cannot use it as the bench database: " + e.what());
  }
}

void set_sync_hook(RunHooks& hooks, db::Store& store, const std::string& db_path,
                   const std::optional<std::string>& sync_to, const Configuration& config) {
  const std::string uri = sync_to ? *sync_to : config.station.sync_to.value_or("");
  // The station id and the URI are settled before the run, so a bad one is refused with
  // nothing stored.
  const std::string station = station_id(store, config);
  if (uri.empty()) return;
  check_central_uri(uri);
  std::ostream* err = hooks.err;
  hooks.finished = [&store, db_path, uri, station, err](int64_t run_id) {
    sync_after_run(store, db_path, run_id, uri, station, err, err);
  };
}

RunEnd run_recipe_in_database(const RecipeFile& recipe, const NewRun& run, RunHooks hooks,
                              const std::function<void(const std::string&)>& notice) {
  db::Store store = open_store(run.db_path, notice);
  set_sync_hook(hooks, store, run.db_path, std::nullopt, run.config);
  try {
    return run_recipe(store, recipe, run, hooks);
  } catch (const instruments::InstrumentError& e) {
    throw InstrumentsUnreachableError(e.what());
  }
}

RecipeFile load_recipe(const std::string& path) {
  try {
    RecipeFile r;
    r.path = path;
    r.text = common::read_text_file(path);
    r.plan = sequencer::load_recipe_text(r.text, path);
    return r;
  } catch (const common::JsonError& e) {
    throw common::InputError(e.what());
  }
}

analysis::AnalysisInputs analysis_inputs(const sequencer::Plan& plan,
                                         const analysis::StationProfile& station,
                                         const std::string& date_iso) {
  analysis::UncertaintyTerms terms = station.uncertainty;
  terms.reference_age_years = analysis::reference_age_years(station, date_iso);
  return {plan.analysis.models(), plan.analysis.estimator, terms, plan.analysis.decision_rule};
}

analysis::AnalysisInputs stored_analysis_inputs(db::Store& store, const db::RunRecord& run) {
  if (const auto stored = store.analysis_inputs(run.id)) return analysis::from_record(*stored);
  // A run recorded before the inputs were stored: read once from its stored recipe and
  // configuration, then kept like a new run's.
  const std::string recipe_where = fmt::format("run {}'s stored recipe", run.id);
  analysis::AnalysisInputs inputs;
  try {
    const auto plan = sequencer::load_recipe_text(run.recipe_text, recipe_where);
    const Configuration config = run.config_json.empty() ? Configuration{} : stored_config(run);
    inputs = analysis_inputs(plan, config.station, run.started_at);
  } catch (const common::JsonError& e) {
    throw common::InputError(e.what());
  }
  store.set_analysis_inputs(analysis::to_record(run.id, inputs));
  return inputs;
}

AnalysisEnd analyse_and_report(db::Store& store, int64_t run_id,
                               const analysis::AnalysisInputs& inputs,
                               const std::string& report_dir, const RunHooks& hooks) {
  const auto dwells = analysis::recorded_dwells(store, run_id);
  const Analysed analysed = analyse(store, run_id, inputs, dwells, hooks);
  AnalysisEnd end;
  end.fitted = analysed.fitted;
  end.verdict = analysed.verdict;
  end.decision = analysed.decision;
  if (!analysed.fitted) return end;
  if (hooks.out)
    *hooks.out << report::render_text(report::build_report(store, run_id, analysed.model, dwells),
                                      hooks.text_width);
  if (!report_dir.empty())
    end.report_base = publish_report(store, run_id, report_dir, hooks, &dwells, false);
  if (const auto c = store.certificate(run_id)) end.certificate = c->number;
  return end;
}

std::optional<std::string> publish(db::Store& store, int64_t run_id, const std::string& report_dir,
                                   const RunHooks& hooks) {
  return publish_report(store, run_id, report_dir, hooks, nullptr, false);
}

db::RunRecord new_run_record(const std::string& recipe_name, const std::string& recipe_text,
                             const Configuration& config, const std::string& operator_name,
                             const InstrumentSet& bench, const instruments::Identity& coil,
                             const instruments::Identity& mag) {
  db::RunRecord r;
  r.uuid = new_uuid();
  r.recipe_name = recipe_name;
  r.recipe_text = recipe_text;
  r.recipe_sha256 = sha256_hex(recipe_text);
  // Stored as a configuration file would say it, so a resume reads it back the same way.
  r.config_json = config.to_json().dump();
  r.coil_model = coil.model;
  r.coil_serial = coil.serial;
  r.coil_firmware = coil.firmware;
  r.mag_model = mag.model;
  r.mag_serial = mag.serial;
  r.mag_firmware = mag.firmware;
  r.operator_name = operator_name;
  r.software_version = common::software_identity();
  r.seed = bench.seed;
  r.started_at = bench.clock->wall_time_iso(bench.clock->now_s());
  r.owner_pid = static_cast<int64_t>(getpid());
  return r;
}

void check_new_run(const RecipeFile& recipe, const NewRun& run) {
  check_instrument_settings(run.config, run.instruments);
  if (!run.report_dir.empty()) check_writable_folder(run.report_dir, "--report-dir");
  if (power_cycles(recipe.plan) && run.config.power == "none")
    throw common::InputError(
        recipe.path + ": the recipe power-cycles the sensor, but the DUT power switch is 'none'");
}

RunEnd run_recipe(db::Store& store, const RecipeFile& recipe, const NewRun& new_run,
                  const RunHooks& hooks) {
  const sequencer::Plan& plan = recipe.plan;
  // A supply cage's fields are set through the coil calibration the station names.
  NewRun run = new_run;
  apply_coil_calibration(store, run.config, now_iso());
  check_new_run(recipe, run);
  // Declared before the instruments, so it is released only after they are closed.
  std::optional<InstrumentLease> bench_lease;
  if (!run.db_path.empty())
    bench_lease.emplace(
        InstrumentLease::take(run.db_path, "running recipe '" + plan.recipe_name + "'"));
  const sequencer::InstrumentTiming timing = instrument_timing(run.config);
  InstrumentSet bench = make_instruments(run.config, run.instruments);
  const instruments::Identity coil_id = bench.coil->identify();
  const instruments::Identity mag_id = bench.magnetometer->identify();
  check_sensor(plan, mag_id, bench.sensor_baud);

  const std::string dut_serial = run.serial ? *run.serial : mag_id.serial;
  const std::vector<std::string> gate_notes = pass_quality_gate(store, run, plan, dut_serial);
  db::RunRecord r = new_run_record(plan.recipe_name, recipe.text, run.config, run.operator_name,
                                   bench, coil_id, mag_id);
  r.dut_serial = dut_serial;
  r.customer = run.customer;
  r.purpose = plan.purpose;
  auto started = store.start_run(r, to_step_records(plan));
  record_traceability(store, started.id, run.config);
  const analysis::AnalysisInputs inputs = analysis_inputs(plan, run.config.station, r.started_at);
  store.set_analysis_inputs(analysis::to_record(started.id, inputs));
  if (hooks.started) hooks.started(started.id);
  for (const auto& note : gate_notes) {
    const bool accepted = note.rfind("accepted", 0) == 0;
    say(hooks.err, "bench: " + note);
    store.add_event(started.id,
                    accepted ? common::EventKind::out_of_control : common::EventKind::warning, note,
                    r.started_at);
  }

  say(hooks.err,
      fmt::format("run {} ({}): recipe '{}', sensor {} {}, {} steps, ~{} of lab time", started.id,
                  r.uuid, plan.recipe_name, mag_id.model, r.dut_serial, plan.steps.size(),
                  common::format_duration(plan.estimated_lab_time_s(timing))));
  Execution e{store, started.id, started.lease, plan,          inputs,
              bench, timing,     run.db_path,   run.report_dir};
  return execute(e, hooks);
}

RunEnd resume_run(db::Store& store, const Resumption& a, const RunHooks& hooks) {
  const auto r = store.run(a.run_id);
  if (!r)
    throw common::NotFoundError(fmt::format("run {}: no such run in {}", a.run_id, a.db_path));
  if (r->status != common::RunStatus::interrupted) {
    std::string why = fmt::format("run {} is {}: only an interrupted run can be resumed", a.run_id,
                                  common::to_string(r->status));
    if (r->status == common::RunStatus::running && r->owner_pid)
      why += fmt::format(" (process {} is still running it)", *r->owner_pid);
    throw common::InputError(why);
  }

  // The recipe the run was started with, not the file on disk, which may have changed since.
  const std::string source = fmt::format("run {}'s stored recipe", a.run_id);
  if (sha256_hex(r->recipe_text) != r->recipe_sha256)
    throw common::InputError(source + " does not match its stored SHA-256: refusing to resume");
  if (is_coil_system_recipe_text(r->recipe_text))
    throw common::InputError(fmt::format(
        "run {} is a coil-system calibration: a sweep cut short is not resumed (the supplies "
        "were made safe); run its recipe again",
        a.run_id));
  sequencer::Plan plan;
  try {
    plan = sequencer::load_recipe_text(r->recipe_text, source);
  } catch (const common::JsonError& e) {
    throw common::InputError(e.what());
  }
  const auto steps = store.steps(a.run_id);
  check_steps_match(plan, steps, a.run_id);
  std::size_t first_not_completed = 0;
  while (first_not_completed < steps.size() &&
         steps[first_not_completed].status == db::StepStatus::completed)
    ++first_not_completed;
  bool backed_up = false;
  const std::size_t from = resume_point(plan, first_not_completed, backed_up);

  const Configuration config = a.config ? *a.config : stored_config(*r);
  InstrumentOptions options;
  options.sim_speed = a.sim_speed;
  std::size_t resumption = 1;
  for (const auto& ev : store.events(a.run_id)) resumption += ev.kind == common::EventKind::resumed;
  if (r->seed) options.seed = resumed_seed(*r->seed, resumption);

  std::optional<InstrumentLease> bench_lease;
  if (!a.db_path.empty())
    bench_lease.emplace(InstrumentLease::take(a.db_path, fmt::format("resuming run {}", a.run_id)));
  InstrumentSet bench = make_instruments(config, options);
  const auto coil_id = bench.coil->identify();
  const auto mag_id = bench.magnetometer->identify();
  // A different sensor would mix two devices' data in one calibration.
  if (mag_id.model != r->mag_model || mag_id.serial != r->mag_serial)
    throw common::InputError(
        fmt::format("the magnetometer identifies as {} {} but run {} was recorded with {} {}",
                    mag_id.model, mag_id.serial, a.run_id, r->mag_model, r->mag_serial));
  if (coil_id.serial != r->coil_serial)
    throw common::InputError(fmt::format("the coil controller identifies as {} but run {} used {}",
                                         coil_id.serial, a.run_id, r->coil_serial));

  std::string message =
      fmt::format("resumed by pid {} at step {}", static_cast<long long>(getpid()), from);
  if (from < first_not_completed)
    message += fmt::format(" (first step not completed: {}; its power session is redone whole)",
                           first_not_completed);
  else if (from < plan.steps.size() && !backed_up)
    message +=
        " (the recipe does not power-cycle the sensor: the steps before and after may "
        "see different sensor offsets)";
  if (from >= plan.steps.size()) message += " (every step was completed: analysis only)";
  if (a.config) message += "; configuration from " + a.config->source;
  if (bench.seed) message += fmt::format("; simulation seed {}", *bench.seed);

  db::RunLease lease = [&] {
    try {
      // On the run's own time line, as every step and event the resumed part records.
      return store.resume_run(a.run_id, static_cast<int64_t>(getpid()), static_cast<int>(from),
                              message, bench.clock->wall_time_iso(bench.clock->now_s()));
    } catch (const db::DbError& e) {
      throw common::InputError(e.what());  // another resume got there first
    }
  }();
  if (hooks.started) hooks.started(a.run_id);
  say(hooks.err, fmt::format("run {} ({}): {}, {} of {} steps to go", a.run_id, r->uuid, message,
                             plan.steps.size() - from, plan.steps.size()));
  const analysis::AnalysisInputs inputs = stored_analysis_inputs(store, *r);
  Execution e{store,     a.run_id,    lease, plan, inputs, bench, instrument_timing(config),
              a.db_path, a.report_dir};
  e.first_step = from;
  return execute(e, hooks);
}

}  // namespace hb::app
