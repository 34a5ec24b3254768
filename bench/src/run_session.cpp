#include "run_session.hpp"

#include <unistd.h>

#include <atomic>
#include <csignal>
#include <filesystem>
#include <iostream>

#include <fmt/format.h>

#include "analysis.hpp"
#include "display.hpp"
#include "errors.hpp"
#include "hb/calib/types.hpp"
#include "hb/sequencer/run.hpp"
#include "recorder.hpp"
#include "report.hpp"
#include "util.hpp"

namespace hb::bench {

namespace {

std::atomic<bool> g_stop{false};
std::atomic<int> g_signals{0};

extern "C" void on_signal(int) {
  g_stop.store(true);
  if (g_signals.fetch_add(1) > 0) {
    static const char msg[] = "\nbench: stopping safely (field to zero, output off)...\n";
    [[maybe_unused]] auto n = write(2, msg, sizeof msg - 1);
  }
}

// Writes <dir>/<serial>/run-<id>.{md,html,json}; returns the path without the extension.
std::string write_reports(const nlohmann::json& doc, const std::string& dir) {
  const std::string base = dir + "/" + safe_file_name(doc.at("serial").get<std::string>()) +
                           "/run-" + std::to_string(doc.at("run").at("id").get<int64_t>());
  write_file_text(base + ".json", doc.dump(2) + "\n");
  write_file_text(base + ".md", report_markdown(doc));
  write_file_text(base + ".html", report_html(doc));
  return base;
}

}  // namespace

void install_stop_handlers() {
  struct sigaction sa {};
  sa.sa_handler = on_signal;
  sigemptyset(&sa.sa_mask);
  sigaction(SIGINT, &sa, nullptr);
  sigaction(SIGTERM, &sa, nullptr);
  sigaction(SIGHUP, &sa, nullptr);  // the terminal closed: the bench must still end safe
  struct sigaction ignore {};
  ignore.sa_handler = SIG_IGN;
  sigemptyset(&ignore.sa_mask);
  sigaction(SIGPIPE, &ignore, nullptr);
}

std::string now_iso() { return instruments::make_real_clock()->wall_time_iso(0.0); }

db::Store open_store(const std::string& path) {
  auto store = [&] {
    try {
      return db::Store::open(path);
    } catch (const db::DbError& e) {
      throw UsageError(path + ": cannot use it as the bench database: " + e.what());
    }
  }();
  for (const auto& r : store.interrupt_dead_runs(now_iso()))
    std::cerr << fmt::format(
        "bench: run {} ({}) was interrupted: {}; `bench resume {}` continues it\n", r.id,
        r.dut_serial, r.reason.value_or("process died"), r.id);
  return store;
}

std::vector<std::string> analysis_models(const sequencer::Plan& plan) {
  std::vector<std::string> models{plan.analysis.model};
  for (const auto& m : plan.analysis.compare)
    if (m != plan.analysis.model) models.push_back(m);
  return models;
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
    const auto base = write_reports(primary.document, report_dir);
    std::cout << "\nReport for " << primary.document.at("serial").get<std::string>() << ": " << base
              << ".md (also .html, .json)\n";
  }
  if (!primary.validated) return kPassed;
  return primary.passed ? kPassed : kValidationFailed;
}

void check_sim_speed(double sim_speed, bool all_simulated) {
  if (sim_speed == 0.0) return;
  if (!(sim_speed > 0.0)) throw UsageError("--sim-speed: must be > 0");
  if (!all_simulated)
    throw UsageError(
        "--sim-speed paces the in-process simulated bench only (coil and "
        "magnetometer \"sim\")");
}

int execute(Execution& e) {
  ProgressDisplay display(stderr, e.quiet);
  Recorder recorder(e.store, e.run_id, *e.bench.clock, display, e.sim_speed);
  sequencer::RunOptions options;
  options.first_step = e.first_step;
  options.assume_yes = e.yes;
  options.stop_requested = &g_stop;
  options.ask = [&](const std::string& message) {
    display.note("operator: " + message + " [Enter to continue, q to abort]");
    std::string line;
    if (!std::getline(std::cin, line)) return false;
    return line != "q" && line != "Q";
  };
  sequencer::RunResult result;
  if (e.first_step < e.plan.steps.size()) {
    const sequencer::Bench instruments{*e.bench.coil, *e.bench.magnetometer, e.bench.power.get(),
                                       *e.bench.clock};
    result = sequencer::run_plan(e.plan, instruments, recorder, options);
  }
  display.finish();
  // Lab time: a simulated run's times follow its virtual clock, as its samples' do.
  const std::string ended = e.bench.clock->wall_time_iso(e.bench.clock->now_s());

  if (result.outcome != sequencer::RunOutcome::completed) {
    e.store.finish_run(e.run_id, to_string(result.outcome), result.reason, ended);
    e.lease.release_and_remove();
    std::cerr << fmt::format("bench: run {} {}: {}\n", e.run_id, to_string(result.outcome),
                             result.reason);
    std::cerr << fmt::format("bench: {} steps completed; every sample recorded is kept in {}\n",
                             e.first_step + result.steps_completed, e.db_path);
    return kFault;
  }
  std::cout << fmt::format("run {} completed: {} valid samples stored in {}\n\n", e.run_id,
                           e.store.count_samples(e.run_id, true), e.db_path);
  const int status = analyse_and_report(e.store, e.run_id, analysis_models(e.plan), e.report_dir);
  e.store.finish_run(e.run_id, "completed", "", ended);
  e.lease.release_and_remove();
  return status;
}

}  // namespace hb::bench
