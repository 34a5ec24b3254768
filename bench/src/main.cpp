// bench: the helmholtz-bench command-line program (product.md "Command line").
#include <CLI/CLI.hpp>
#include <cstdio>
#include <exception>

#include "commands.hpp"
#include "errors.hpp"
#include "run_session.hpp"

int main(int argc, char** argv) {
  using namespace hb::bench;
  CLI::App app{"helmholtz-bench: automated magnetometer calibration on a Helmholtz-coil bench"};
  app.require_subcommand(1);
  app.set_version_flag("--version", HB_VERSION);

  RunArgs run;
  auto* c_run = app.add_subcommand("run", "Run a recipe, store it, fit, validate and report");
  c_run->add_option("recipe", run.recipe, "Recipe file (JSON)")->required();
  c_run->add_option("--config", run.config, "Bench configuration file (JSON)");
  c_run->add_option("--db", run.db, "SQLite database (default $BENCH_DB or ./bench.db)");
  c_run->add_option("--serial", run.serial, "DUT serial (default: read from the sensor)");
  c_run->add_option("--operator", run.operator_name, "Operator name stored with the run");
  c_run->add_option("--seed", run.seed, "Seed of the simulated bench");
  c_run->add_option("--coil", run.coil,
                    "Coil controller: sim | modbus-tcp://HOST:PORT?unit=1 | "
                    "modbus-rtu:///dev/ttyX?baud=19200&unit=1");
  c_run->add_option("--mag", run.mag, "Magnetometer: sim | hmr2300:///dev/ttyX?baud=9600&id=00");
  // The same three words the configuration file accepts (bench_config.cpp).
  c_run->add_option("--power", run.power, "DUT power: sim | coil-relay | none")
      ->check(CLI::IsMember({"sim", "coil-relay", "none"}));
  c_run->add_option("--report-dir", run.report_dir, "Folder for the reports (default ./reports)");
  c_run->add_flag("--yes", run.yes, "Answer recipe prompts (unattended runs)");
  c_run->add_flag("--quiet", run.quiet, "No progress display");
  // Hidden, for tests: lab seconds per real second of the simulated bench (see Recorder).
  c_run->add_option("--sim-speed", run.sim_speed)->group("");

  ResumeArgs resume;
  auto* c_resume = app.add_subcommand(
      "resume", "Continue an interrupted run on its stored recipe and configuration");
  c_resume->add_option("run", resume.run, "Run id (an interrupted run)")->required();
  c_resume->add_option("--db", resume.db, "SQLite database (default $BENCH_DB or ./bench.db)");
  c_resume->add_option("--config", resume.config,
                       "Bench configuration to use instead of the stored one (the instruments "
                       "must identify as the run's)");
  c_resume->add_option("--report-dir", resume.report_dir,
                       "Folder for the reports (default ./reports)");
  c_resume->add_flag("--yes", resume.yes, "Answer recipe prompts (unattended runs)");
  c_resume->add_flag("--quiet", resume.quiet, "No progress display");
  c_resume->add_option("--sim-speed", resume.sim_speed)->group("");

  std::string check_recipe;
  auto* c_check =
      app.add_subcommand("check", "Validate a recipe and print its plan; touches nothing");
  c_check->add_option("recipe", check_recipe, "Recipe file (JSON)")->required();

  std::string db;
  std::optional<std::string> serial;
  auto* c_runs = app.add_subcommand("runs", "List stored runs");
  c_runs->add_option("--db", db, "SQLite database");
  c_runs->add_option("--serial", serial, "Only runs of this DUT serial");

  long long show_run = 0;
  auto* c_show = app.add_subcommand("show", "Show one stored run");
  c_show->add_option("run", show_run, "Run id")->required();
  c_show->add_option("--db", db, "SQLite database");

  ReportArgs rep;
  auto* c_report = app.add_subcommand(
      "report", "Report a calibration (latest completed run of a serial, or a run)");
  auto* o_serial = c_report->add_option("--serial", rep.serial, "DUT serial");
  auto* o_run = c_report->add_option("--run", rep.run, "Run id");
  o_serial->excludes(o_run);
  c_report->add_option("--format", rep.format, "md | html | json")
      ->check(CLI::IsMember({"json", "md", "html"}));
  c_report->add_option("--out", rep.out, "Output file (default stdout)");
  c_report->add_option("--model", rep.model, "Model (default: the run's primary model)");
  c_report->add_option("--db", rep.db, "SQLite database");

  CorrectArgs cor;
  auto* c_correct =
      app.add_subcommand("correct", "Apply a calibration to readings (CSV x_nT,y_nT,z_nT)");
  auto* o_cal =
      c_correct->add_option("--calibration", cor.calibration, "Calibration document (JSON)");
  auto* o_cser =
      c_correct->add_option("--serial", cor.serial, "Use the stored calibration of this serial");
  o_cal->excludes(o_cser);
  c_correct
      ->add_option("--model", cor.model, "paper | paper-no-b | affine (default: the document's)")
      ->check(CLI::IsMember({"paper", "paper-no-b", "affine"}));
  c_correct->add_option("--in", cor.in, "Input CSV (default stdin)");
  c_correct->add_option("--out", cor.out, "Output CSV (default stdout)");
  c_correct->add_option("--db", cor.db, "SQLite database (with --serial)");

  long long fit_run = 0;
  std::vector<std::string> fit_models;
  auto* c_fit =
      app.add_subcommand("fit", "Re-analyse a stored run (adds fit rows, never overwrites)");
  c_fit->add_option("run", fit_run, "Run id")->required();
  c_fit->add_option("--model", fit_models, "Model(s) to fit")
      ->required()
      ->check(CLI::IsMember({"paper", "paper-no-b", "affine"}));
  c_fit->add_option("--db", db, "SQLite database");

  SimArgs sim;
  auto* c_sim = app.add_subcommand(
      "sim", "The simulated bench behind the real protocols (Modbus TCP + HMR2300 pty)");
  c_sim->add_option("--coil-listen", sim.coil_listen,
                    "Modbus TCP HOST:PORT (default 127.0.0.1:1502)");
  c_sim->add_option("--hmr2300-link", sim.hmr2300_link, "Path of the HMR2300 pty link");
  c_sim->add_option("--config", sim.config, "Bench configuration (its \"sim\" object)");
  c_sim->add_option("--seed", sim.seed, "Seed");

  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    const int code = app.exit(e);
    return code == 0 ? 0 : kBadInput;
  }

  try {
    if (db.empty()) db = default_db_path();
    if (*c_run) {
      if (run.db.empty()) run.db = default_db_path();
      return cmd_run(run);
    }
    if (*c_resume) {
      if (resume.db.empty()) resume.db = default_db_path();
      return cmd_resume(resume);
    }
    if (*c_check) return cmd_check(check_recipe);
    if (*c_runs) {
      return cmd_runs(db, serial);
    }
    if (*c_show) {
      return cmd_show(db, show_run);
    }
    if (*c_report) {
      if (rep.db.empty()) rep.db = default_db_path();
      if (!rep.serial && !rep.run) throw UsageError("report: give --serial SN or --run RUN");
      return cmd_report(rep);
    }
    if (*c_correct) {
      if (cor.db.empty()) cor.db = default_db_path();
      if (!cor.calibration && !cor.serial)
        throw UsageError("correct: give --calibration FILE or --serial SN");
      return cmd_correct(cor);
    }
    if (*c_fit) {
      return cmd_fit(db, fit_run, fit_models);
    }
    if (*c_sim) return cmd_sim(sim);
  } catch (const UsageError& e) {
    std::fprintf(stderr, "bench: %s\n", e.what());
    return kBadInput;
  } catch (const std::exception& e) {
    std::fprintf(stderr, "bench: %s\n", e.what());
    return kFault;
  }
  return kBadInput;
}
