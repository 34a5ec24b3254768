// bench run / check / fit: a recipe from file to stored, fitted, validated and reported run.
#include <unistd.h>

#include <algorithm>
#include <csignal>
#include <cstdlib>
#include <iostream>

#include <fmt/format.h>

#include "analysis.hpp"
#include "bench_setup.hpp"
#include "commands.hpp"
#include "errors.hpp"
#include "hb/calib/types.hpp"
#include "hb/db/store.hpp"
#include "hb/sequencer/recipe.hpp"
#include "hb/sequencer/run.hpp"
#include "recorder.hpp"
#include "report.hpp"
#include "util.hpp"

namespace hb::bench {

namespace {

std::atomic<bool> g_stop{false};
std::atomic<int> g_signals{0};

// A first Ctrl-C asks for a safe stop; later ones only say it is under way: the safe state is
// never skipped (issue 4 §1).
extern "C" void on_signal(int) {
  g_stop.store(true);
  if (g_signals.fetch_add(1) > 0) {
    static const char msg[] = "\nbench: stopping safely (field to zero, output off)...\n";
    [[maybe_unused]] auto n = write(2, msg, sizeof msg - 1);
  }
}

void install_signal_handlers() {
  struct sigaction sa {};
  sa.sa_handler = on_signal;
  sigemptyset(&sa.sa_mask);
  sigaction(SIGINT, &sa, nullptr);
  sigaction(SIGTERM, &sa, nullptr);
}

sequencer::Plan load_plan(const std::string& path) {
  try {
    return sequencer::load_recipe_file(path);
  } catch (const sequencer::RecipeError& e) {
    throw UsageError(e.what());
  }
}

std::vector<std::string> analysis_models(const sequencer::Plan& plan) {
  std::vector<std::string> models{plan.analysis.model};
  for (const auto& m : plan.analysis.compare)
    if (m != plan.analysis.model) models.push_back(m);
  return models;
}

std::string now_iso() { return instruments::make_real_clock()->wall_time_iso(0.0); }

// Writes <dir>/<serial>/run-<id>.{md,json}; returns the Markdown path.
std::string write_reports(const nlohmann::json& doc, const std::string& dir) {
  const std::string base = dir + "/" + safe_file_name(doc.at("serial").get<std::string>()) +
                           "/run-" + std::to_string(doc.at("run").at("id").get<int64_t>());
  write_file_text(base + ".json", doc.dump(2) + "\n");
  write_file_text(base + ".md", report_markdown(doc));
  return base + ".md";
}

int analyse_and_report(db::Store& store, int64_t run_id, const std::vector<std::string>& models,
                       const std::string& report_dir) {
  std::vector<ModelOutcome> outcomes;
  try {
    outcomes = analyse_run(store, run_id, models, now_iso());
  } catch (const calib::CalibError& e) {
    std::cerr << "bench: run " << run_id << ": the fit failed: " << e.what() << "\n";
    store.add_event(run_id, "fit_failed", e.what(), now_iso());
    return kValidationFailed;
  }
  const auto& primary = outcomes.front();
  std::cout << validation_table_text(primary.document);
  if (!report_dir.empty()) {
    const auto path = write_reports(primary.document, report_dir);
    std::cout << "\nReport for " << primary.document.at("serial").get<std::string>() << ": " << path
              << "\n";
  }
  if (!primary.validated) return kPassed;
  return primary.passed ? kPassed : kValidationFailed;
}

}  // namespace

std::string default_db_path() {
  const char* env = std::getenv("BENCH_DB");
  return env && *env ? env : "bench.db";
}

int cmd_check(const std::string& recipe) {
  const auto plan = load_plan(recipe);
  std::cout << fmt::format("{}: recipe '{}', sensor {} at {} Hz {}\n", recipe, plan.recipe_name,
                           plan.sensor.model, plan.sensor.rate_hz,
                           instruments::to_string(plan.sensor.format));
  std::cout << fmt::format("{:>4}  {:<11} {:<10} {:<40} {:>8} {:>8}\n", "#", "kind", "role", "step",
                           "settle_s", "samples");
  for (const auto& s : plan.steps)
    std::cout << fmt::format("{:>4}  {:<11} {:<10} {:<40} {:>8.1f} {:>8}\n", s.index,
                             sequencer::to_string(s.kind), sequencer::to_string(s.role), s.label,
                             s.kind == sequencer::StepKind::dwell ? s.settle_s : 0.0, s.samples);
  std::cout << fmt::format(
      "{} steps, {} samples in total, estimated lab time {:.0f} s ({}); analysis {}",
      plan.steps.size(), plan.total_samples(), plan.estimated_lab_time_s(),
      format_duration(plan.estimated_lab_time_s()), plan.analysis.model);
  for (const auto& m : plan.analysis.compare) std::cout << ", " << m;
  std::cout << "\n";
  return kPassed;
}

int cmd_run(const RunArgs& a) {
  // Everything that can be refused is refused before an instrument moves or a run is stored.
  const auto plan = load_plan(a.recipe);
  const std::string recipe_text = sequencer::read_text_file(a.recipe);
  auto config = load_bench_config(a.config);
  if (a.coil) config.coil = *a.coil;
  if (a.mag) config.magnetometer = *a.mag;
  if (a.power) config.power = *a.power;
  if (a.seed) config.sim.seed = *a.seed;
  config.raw["coil"] = config.coil;
  config.raw["magnetometer"] = config.magnetometer;
  config.raw["power"] = config.power;
  if (config.all_simulated()) config.raw["seed"] = config.sim.seed;

  const bool power_cycles = std::any_of(plan.steps.begin(), plan.steps.end(), [](const auto& s) {
    return s.kind == sequencer::StepKind::power_cycle;
  });
  if (power_cycles && config.power == "none")
    throw UsageError(a.recipe +
                     ": the recipe power-cycles the sensor, but the DUT power switch is 'none'");

  auto store = db::Store::open(a.db);
  BenchInstruments bench;
  instruments::Identity coil_id, mag_id;
  try {
    bench = make_instruments(config);
    coil_id = bench.coil->identify();
    mag_id = bench.magnetometer->identify();
  } catch (const instruments::InstrumentError& e) {
    std::cerr << "bench: cannot reach the instruments: " << e.what() << "\n";
    return kFault;
  }

  db::RunRecord r;
  r.uuid = new_uuid();
  r.recipe_name = plan.recipe_name;
  r.recipe_text = recipe_text;
  r.recipe_sha256 = sha256_hex(recipe_text);
  r.config_json = config.raw.dump();
  r.coil_model = coil_id.model;
  r.coil_serial = coil_id.serial;
  r.coil_firmware = coil_id.firmware;
  r.mag_model = mag_id.model;
  r.mag_serial = mag_id.serial;
  r.mag_firmware = mag_id.firmware;
  r.dut_serial = a.serial ? *a.serial : mag_id.serial;
  r.operator_name = a.operator_name;
  r.software_version = HB_VERSION;
  if (config.all_simulated()) r.seed = config.sim.seed;
  r.started_at = bench.clock->wall_time_iso(bench.clock->now_s());
  r.owner_pid = static_cast<int64_t>(getpid());
  const int64_t run_id = store.create_run(r);
  store.insert_planned_steps(run_id, to_step_records(plan));

  ProgressDisplay display(stderr, a.quiet);
  display.note(fmt::format("run {} ({}): recipe '{}', sensor {} {}, {} steps, ~{} of lab time",
                           run_id, r.uuid, plan.recipe_name, mag_id.model, r.dut_serial,
                           plan.steps.size(), format_duration(plan.estimated_lab_time_s())));
  Recorder recorder(store, run_id, *bench.clock, display);
  install_signal_handlers();
  sequencer::RunOptions options;
  options.assume_yes = a.yes;
  options.stop_requested = &g_stop;
  options.ask = [&](const std::string& message) {
    display.note("operator: " + message + " [Enter to continue, q to abort]");
    std::string line;
    if (!std::getline(std::cin, line)) return false;
    return line != "q" && line != "Q";
  };
  const sequencer::Bench instruments{*bench.coil, *bench.magnetometer, bench.power.get(),
                                     *bench.clock};
  const auto result = sequencer::run_plan(plan, instruments, recorder, options);
  display.finish();
  const std::string ended = bench.clock->wall_time_iso(bench.clock->now_s());
  store.finish_run(run_id, to_string(result.outcome), result.reason, ended);

  if (result.outcome != sequencer::RunOutcome::completed) {
    std::cerr << fmt::format("bench: run {} {}: {}\n", run_id, to_string(result.outcome),
                             result.reason);
    std::cerr << fmt::format("bench: {} steps completed; every sample recorded is kept in {}\n",
                             result.steps_completed, a.db);
    return kFault;
  }
  std::cout << fmt::format("run {} completed: {} valid samples stored in {}\n\n", run_id,
                           store.count_samples(run_id, true), a.db);
  return analyse_and_report(store, run_id, analysis_models(plan), a.report_dir);
}

int cmd_fit(const std::string& db_path, long long run, const std::vector<std::string>& models) {
  auto store = db::Store::open(db_path);
  const auto r = store.run(run);
  if (!r) throw UsageError("run " + std::to_string(run) + ": no such run in " + db_path);
  if (r->status != "completed")
    throw UsageError("run " + std::to_string(run) + " is " + r->status + ", not completed");
  return analyse_and_report(store, run, models, "");
}

}  // namespace hb::bench
