// bench run / resume / check / fit: a recipe from file to stored, fitted, validated and
// reported run.
#include <unistd.h>

#include <cstdlib>
#include <iostream>
#include <memory>

#include <fmt/format.h>

#include "cli.hpp"
#include "hb/app/certificates.hpp"
#include "hb/app/coil_calibration.hpp"
#include "hb/app/files.hpp"
#include "hb/app/instrument_factory.hpp"
#include "hb/app/plan_summary.hpp"
#include "hb/app/session.hpp"
#include "hb/common/errors.hpp"
#include "hb/common/text.hpp"
#include "hb/report/report.hpp"
#include "hb/report/verdict.hpp"
#include "progress_display.hpp"
#include "terminal.hpp"

namespace hb::cli {

namespace {

// Who answers a prompt at this terminal: the run's operator, else the login name.
std::string terminal_operator(const std::string& operator_name) {
  if (!operator_name.empty()) return operator_name;
  const char* user = std::getenv("USER");
  return user ? user : "";
}

// What the technician at a terminal sees and answers during a run: every line within the
// terminal's width, results on stdout and the run's course on stderr.
struct TerminalRun {
  WrappedLines out_lines{std::cout, output_width(STDOUT_FILENO)};
  WrappedLines err_lines{std::cerr, output_width(STDERR_FILENO)};
  std::ostream out{&out_lines};
  std::ostream err{&err_lines};
  ProgressDisplay display;
  app::RunHooks hooks;

  TerminalRun(bool quiet, bool yes, const std::string& operator_name = "")
      : display(stderr, quiet, output_width(STDERR_FILENO).value_or(std::string::npos)) {
    hooks.live = &display;
    hooks.assume_yes = yes;
    hooks.stop = &stop_requested();
    hooks.out = &out;
    hooks.err = &err;
    hooks.text_width = layout_width(STDOUT_FILENO);
    hooks.measured = [this] { display.finish(); };
    hooks.ask = [this, who = terminal_operator(operator_name)](const std::string& message) {
      display.note("operator: " + message + " [Enter to continue, q to abort]");
      sequencer::PromptAnswer a;
      a.by = who;
      std::string line;
      // The end of input is no answer: nobody is there to confirm.
      a.proceed = static_cast<bool>(std::getline(std::cin, line)) && line != "q" && line != "Q";
      a.answer = line;
      a.at = app::now_iso();
      return a;
    };
  }
};

// The run's last line, the one a technician looks for: its verdict, then what to find it by
// (the certificate of a calibration, else the run), then the PDF, the report a person hands
// on, when the line has room for it (the report line above names it in any case).
std::string verdict_line(db::Store& store, const app::RunEnd& end, std::size_t width) {
  const report::Verdict verdict = report::run_verdict(store, end.run_id);
  std::string line = "RESULT: " + std::string(report::verdict_word(verdict));
  if (end.status != common::RunStatus::completed)
    return line + fmt::format("  run {} {}", end.run_id, common::to_string(end.status));
  const auto certificate = store.certificate(end.run_id);
  line +=
      certificate ? "  certificate " + certificate->number : fmt::format("  run {}", end.run_id);
  if (end.report_base) {
    const std::string pdf = *end.report_base + ".pdf";
    if (common::display_width(line) + 2 + common::display_width(pdf) <= width) line += "  " + pdf;
  }
  return line;
}

int run_end(TerminalRun& terminal, db::Store& store, const app::RunEnd& end) {
  terminal.display.finish();
  terminal.err.flush();
  terminal.out << verdict_line(store, end, output_width(STDOUT_FILENO).value_or(std::string::npos))
               << "\n"
               << std::flush;
  return exit_status(end.verdict);
}

void add_session_flags(CLI::App* c, bool& yes, bool& quiet, std::string& report_dir,
                       double& sim_speed) {
  c->add_option("--report-dir", report_dir, "Folder for the reports")->capture_default_str();
  c->add_flag("--yes", yes, "Answer recipe prompts (unattended runs)");
  c->add_flag("--quiet", quiet, "No progress display");
  c->add_option("--sim-speed", sim_speed,
                "Pace the in-process simulated bench at this many times real time (0: as fast "
                "as it computes)")
      ->capture_default_str();
}

struct RunArgs {
  std::string recipe;
  std::optional<std::string> config;
  std::string db;
  std::optional<std::string> serial;
  std::string operator_name;
  std::string customer;
  std::optional<unsigned long long> seed;
  std::optional<std::string> coil, mag, power;
  std::optional<std::string> sync_to;
  std::string report_dir = "reports";
  bool yes = false;
  bool quiet = false;
  double sim_speed = 0.0;
  std::optional<std::string> accept_out_of_control;
  std::string by;
};

int run(const RunArgs& a) {
  // Everything that can be refused is refused before an instrument moves or a run is stored.
  for (const auto& [option, text] :
       {std::pair{"--serial", a.serial.value_or("")}, std::pair{"--operator", a.operator_name},
        std::pair{"--customer", a.customer}})
    if (const std::string why = common::unsafe_text(text); !why.empty())
      throw UsageError(std::string(option) + " cannot be used: " + why);
  if (app::is_coil_system_recipe(a.recipe))
    return run_coil_system(
        {a.recipe, a.config, a.db, a.coil, a.operator_name, a.seed, a.report_dir, a.sim_speed});
  const app::RecipeFile recipe = app::load_recipe(a.recipe);
  app::NewRun run;
  run.config = app::load_configuration(a.config);
  app::override_instruments(run.config, a.coil, a.mag, a.power);
  run.instruments.seed = a.seed;
  run.instruments.sim_speed = a.sim_speed;
  run.serial = a.serial;
  run.operator_name = a.operator_name;
  run.customer = a.customer;
  run.accept_out_of_control = a.accept_out_of_control;
  run.accepted_by = a.by.empty() ? terminal_operator(a.operator_name) : a.by;
  run.db_path = a.db;
  run.report_dir = a.report_dir;
  app::check_new_run(recipe, run);

  // Before anything can move: a Ctrl-C from here on ends in the safe state, not in death.
  install_stop_handlers();
  auto store = app::open_store(a.db, notice);
  TerminalRun terminal(a.quiet, a.yes, a.operator_name);
  app::set_sync_hook(terminal.hooks, store, a.db, a.sync_to, run.config);
  try {
    return run_end(terminal, store, app::run_recipe(store, recipe, run, terminal.hooks));
  } catch (const instruments::InstrumentError& e) {
    std::cerr << "bench: cannot reach the instruments: " << e.what() << "\n";
    return kFault;
  }
}

struct ResumeArgs {
  long long run = 0;
  std::string db;
  std::optional<std::string> config;
  std::optional<std::string> sync_to;
  std::string report_dir = "reports";
  bool yes = false;
  bool quiet = false;
  double sim_speed = 0.0;
};

int resume(const ResumeArgs& a) {
  auto store = app::open_existing_store(a.db, notice);
  app::Resumption r;
  r.run_id = a.run;
  if (a.config) r.config = app::load_configuration(a.config);
  r.db_path = a.db;
  r.report_dir = a.report_dir;
  r.sim_speed = a.sim_speed;
  install_stop_handlers();
  TerminalRun terminal(a.quiet, a.yes);
  app::set_sync_hook(terminal.hooks, store, a.db, a.sync_to,
                     r.config ? *r.config : app::load_configuration(std::nullopt));
  try {
    return run_end(terminal, store, app::resume_run(store, r, terminal.hooks));
  } catch (const instruments::InstrumentError& e) {
    std::cerr << "bench: cannot reach the instruments: " << e.what() << "\n";
    return kFault;
  }
}

struct CheckArgs {
  std::string recipe;
  std::optional<std::string> config;
  bool json = false;
};

int check(const CheckArgs& a) {
  if (app::is_coil_system_recipe(a.recipe)) return check_coil_system(a.recipe, a.config);
  const auto recipe = app::load_recipe(a.recipe);
  const auto config = app::load_configuration(a.config);
  // A calibration's certificate would carry the bias; a check run, which certifies nothing,
  // is told of it.
  if (const auto why = app::settling_shortfall(recipe.plan, config)) {
    if (recipe.plan.purpose == "calibration") throw common::InputError(a.recipe + ": " + *why);
    std::cerr << "bench: warning: " << *why << "\n";
  }
  for (const auto& w : app::plan_warnings(recipe.plan, config))
    std::cerr << "bench: warning: " << w << "\n";
  if (a.json) {
    std::cout << app::plan_summary(recipe, config).dump(2) << "\n";
    return kPassed;
  }
  const std::string& path = a.recipe;
  const auto& plan = recipe.plan;
  std::cout << fmt::format("{}: recipe '{}', sensor {} at {} Hz {}\n", path, plan.recipe_name,
                           plan.sensor.model, plan.sensor.rate_hz,
                           instruments::to_string(plan.sensor.format));
  std::cout << fmt::format("{:>4}  {:<11} {:<10} {:<40} {:>8} {:>8}\n", "#", "kind", "role", "step",
                           "settle_s", "samples");
  for (const auto& s : plan.steps)
    std::cout << fmt::format("{:>4}  {:<11} {:<10} {:<40} {:>8.1f} {:>8}\n", s.index,
                             sequencer::to_string(s.kind), sequencer::to_string(s.role), s.label,
                             s.kind == sequencer::StepKind::dwell ? s.settle_s : 0.0, s.samples);
  const double lab_time_s = plan.estimated_lab_time_s(app::instrument_timing(config));
  // Seconds for a script, and minutes and hours for a person when there are more than 60.
  const std::string lab_time = lab_time_s < 59.5 ? fmt::format("{:.0f} s", lab_time_s)
                                                 : fmt::format("{:.0f} s ({})", lab_time_s,
                                                               common::format_duration(lab_time_s));
  std::cout << fmt::format("{} steps, {} samples in total, estimated lab time {}; analysis {}",
                           plan.steps.size(), plan.total_samples(), lab_time,
                           calib::to_string(plan.analysis.model));
  for (const auto m : plan.analysis.compare) std::cout << ", " << calib::to_string(m);
  std::cout << "\n";
  return kPassed;
}

std::string amended_by(const std::string& by) {
  if (!by.empty()) return by;
  const char* user = std::getenv("USER");
  return user ? user : "";
}

struct FitArgs {
  long long run = 0;
  std::vector<std::string> models;
  std::string db;
  std::optional<std::string> amend;  // the reason for an amended certificate
  std::string by;                    // who amends it; $USER when not given
  std::string report_dir = "reports";
};

int fit(const FitArgs& a) {
  const std::string& db_path = a.db;
  const long long run = a.run;
  const std::vector<std::string>& models = a.models;
  auto store = app::open_existing_store(db_path, notice);
  const auto r = store.run(run);
  if (!r) throw common::NotFoundError(fmt::format("run {}: no such run in {}", run, db_path));
  if (r->status != common::RunStatus::completed)
    throw common::InputError(
        fmt::format("run {} is {}, not completed", run, common::to_string(r->status)));
  app::check_reanalysis(store, run, a.amend);
  // The run's own estimator and station terms, with the models asked for.
  auto inputs = app::stored_analysis_inputs(store, *r);
  inputs.models.clear();
  for (const auto& name : models) {
    const auto m = calib::model_from_string(name);
    if (!m)
      throw common::InputError("unknown model '" + name + "' (" + calib::known_models() + ")");
    inputs.models.push_back(*m);
  }
  app::RunHooks hooks;
  hooks.out = &std::cout;
  hooks.err = &std::cerr;
  // An amendment's results are printed once it is made: until then the report states the
  // certificate it replaces, on the analysis that one was issued on.
  if (a.amend) hooks.out = nullptr;
  auto end = app::analyse_and_report(store, run, inputs, "", hooks);
  if (a.amend && end.fitted) {
    const auto made =
        app::amend_certificate(store, run, *a.amend, amended_by(a.by), app::now_iso());
    std::cout << fmt::format("certificate {} {}: replaces certificate {} ({})\n", made.number,
                             made.status == "draft" ? "drafted, awaiting approval" : "issued",
                             *made.replaces, *a.amend);
    end.certificate = made.number;
    hooks.out = &std::cout;
    std::cout << report::render_text(report::build_report(store, run, models.front()));
    if (!a.report_dir.empty()) end.report_base = app::publish(store, run, a.report_dir, hooks);
  }
  // As a run ends, one line with the verdict: this fit's, of the model asked for first.
  const report::Verdict verdict = !end.fitted    ? report::Verdict::no_fit
                                  : end.decision ? report::decision_verdict(*end.decision)
                                                 : report::Verdict::not_validated;
  std::cout << "RESULT: " << report::verdict_word(verdict) << "  model " << models.front()
            << (end.certificate ? "  certificate " + *end.certificate
                                : fmt::format("  run {}", run))
            << "\n";
  return exit_status(end.verdict);
}

std::vector<std::string> model_names() {
  std::vector<std::string> names;
  for (const auto m : calib::all_models()) names.emplace_back(calib::to_string(m));
  return names;
}

}  // namespace

void add_run_commands(CLI::App& app, Commands& commands) {
  auto run_args = std::make_shared<RunArgs>();
  auto* c_run = app.add_subcommand("run", "Run a recipe, store it, fit, validate and report");
  c_run->add_option("recipe", run_args->recipe, "Recipe file (JSON)")->required();
  c_run
      ->add_option("--config", run_args->config,
                   "Bench configuration file (JSON): instruments, station, simulated truth")
      ->envname("BENCH_CONFIG");
  add_db_option(*c_run, run_args->db);
  c_run->add_option("--serial", run_args->serial, "DUT serial (default: read from the sensor)");
  c_run->add_option("--operator", run_args->operator_name, "Operator name stored with the run");
  c_run->add_option("--accept-out-of-control", run_args->accept_out_of_control,
                    "Calibrate while a check standard is out of control, for this reason");
  c_run->add_option("--by", run_args->by, "Who accepts that (default: the operator, else $USER)");
  c_run->add_option("--customer", run_args->customer,
                    "Whom the calibration is for (on its certificate)");
  c_run->add_option("--seed", run_args->seed, "Seed of the simulated bench");
  c_run->add_option("--coil", run_args->coil,
                    "Coil controller: sim | modbus-tcp://HOST:PORT?unit=1 | "
                    "modbus-rtu:///dev/ttyX?baud=19200&unit=1 | sim-supplies | "
                    "scpi-supplies://HOST:PORT,HOST:PORT,HOST:PORT (default: the "
                    "configuration's, else sim)");
  c_run->add_option("--mag", run_args->mag,
                    "Magnetometer: sim | hmr2300:///dev/ttyX?baud=9600&id=00 (default: the "
                    "configuration's, else sim)");
  c_run
      ->add_option("--power", run_args->power,
                   "DUT power: sim | coil-relay | none (default: the configuration's, else sim)")
      ->check(CLI::IsMember({"sim", "coil-relay", "none"}));
  add_session_flags(c_run, run_args->yes, run_args->quiet, run_args->report_dir,
                    run_args->sim_speed);
  c_run->add_option("--sync-to", run_args->sync_to,
                    "When the run ends, sync it to this central store (postgresql://…; "
                    "default: the configuration's station.sync_to)");
  commands.push_back({c_run, [run_args] { return run(*run_args); }});

  auto resume_args = std::make_shared<ResumeArgs>();
  auto* c_resume = app.add_subcommand(
      "resume", "Continue an interrupted run on its stored recipe and configuration");
  c_resume->add_option("run", resume_args->run, "Run id (an interrupted run)")->required();
  add_db_option(*c_resume, resume_args->db);
  c_resume->add_option("--config", resume_args->config,
                       "Bench configuration to use instead of the stored one (the instruments "
                       "must identify as the run's)");
  add_session_flags(c_resume, resume_args->yes, resume_args->quiet, resume_args->report_dir,
                    resume_args->sim_speed);
  c_resume->add_option("--sync-to", resume_args->sync_to,
                       "When the run ends, sync it to this central store (postgresql://…)");
  commands.push_back({c_resume, [resume_args] { return resume(*resume_args); }});

  auto check_args = std::make_shared<CheckArgs>();
  auto* c_check =
      app.add_subcommand("check", "Validate a recipe and print its plan; touches nothing");
  c_check->add_option("recipe", check_args->recipe, "Recipe file (JSON)")->required();
  c_check
      ->add_option("--config", check_args->config,
                   "Bench configuration the plan would run on (JSON)")
      ->envname("BENCH_CONFIG");
  c_check->add_flag("--json", check_args->json, "The plan as JSON, for programs");
  commands.push_back({c_check, [check_args] { return check(*check_args); }});

  auto fit_args = std::make_shared<FitArgs>();
  auto* c_fit =
      app.add_subcommand("fit", "Re-analyse a stored run (adds fit rows, never overwrites)");
  c_fit->add_option("run", fit_args->run, "Run id")->required();
  c_fit->add_option("--model", fit_args->models, "Model(s) to fit")
      ->required()
      ->check(CLI::IsMember(model_names()));
  add_db_option(*c_fit, fit_args->db);
  c_fit->add_option("--amend", fit_args->amend,
                    "Issue an amended certificate, for this reason, replacing the issued one");
  c_fit->add_option("--by", fit_args->by, "Who amends the certificate (default: $USER)");
  c_fit
      ->add_option("--report-dir", fit_args->report_dir,
                   "Folder for the amended certificate's reports")
      ->capture_default_str();
  commands.push_back({c_fit, [fit_args] { return fit(*fit_args); }});
}

}  // namespace hb::cli
