// bench run / check / fit: a recipe from file to stored, fitted, validated and reported run.
#include <unistd.h>

#include <algorithm>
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
#include "run_session.hpp"
#include "util.hpp"

namespace hb::bench {

namespace {

sequencer::Plan load_plan(const std::string& path) {
  try {
    return sequencer::load_recipe_file(path);
  } catch (const sequencer::RecipeError& e) {
    throw UsageError(e.what());
  }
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
  // Stored as a configuration file would say it, so a resume reads it back the same way.
  if (config.all_simulated()) config.raw["sim"]["seed"] = config.sim.seed;

  const bool power_cycles = std::any_of(plan.steps.begin(), plan.steps.end(), [](const auto& s) {
    return s.kind == sequencer::StepKind::power_cycle;
  });
  if (power_cycles && config.power == "none")
    throw UsageError(a.recipe +
                     ": the recipe power-cycles the sensor, but the DUT power switch is 'none'");

  check_sim_speed(a.sim_speed, config.all_simulated());

  // Before anything can move: a Ctrl-C from here on ends in the safe state, not in death.
  install_stop_handlers();
  auto store = open_store(a.db);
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
  auto started = store.start_run(r, to_step_records(plan));

  std::cerr << fmt::format("run {} ({}): recipe '{}', sensor {} {}, {} steps, ~{} of lab time\n",
                           started.id, r.uuid, plan.recipe_name, mag_id.model, r.dut_serial,
                           plan.steps.size(), format_duration(plan.estimated_lab_time_s()));
  Execution e{store, started.id, started.lease, plan, bench, a.db, a.report_dir};
  e.yes = a.yes;
  e.quiet = a.quiet;
  e.sim_speed = a.sim_speed;
  return execute(e);
}

int cmd_fit(const std::string& db_path, long long run, const std::vector<std::string>& models) {
  auto store = open_store(db_path);
  const auto r = store.run(run);
  if (!r) throw UsageError("run " + std::to_string(run) + ": no such run in " + db_path);
  if (r->status != "completed")
    throw UsageError("run " + std::to_string(run) + " is " + r->status + ", not completed");
  return analyse_and_report(store, run, models, "");
}

}  // namespace hb::bench
