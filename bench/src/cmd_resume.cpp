// bench resume: continues a run whose process died, on the recipe and bench it was started
// with, from the start of the power session of its first step not completed.
#include <unistd.h>

#include <filesystem>
#include <iostream>

#include <fmt/format.h>
#include <nlohmann/json.hpp>

#include "bench_config.hpp"
#include "bench_setup.hpp"
#include "commands.hpp"
#include "errors.hpp"
#include "hb/db/store.hpp"
#include "hb/sequencer/recipe.hpp"
#include "hb/sim/config.hpp"
#include "run_session.hpp"
#include "util.hpp"

namespace hb::bench {

namespace {

using nlohmann::json;

// The configuration as cmd_run stored it: the instrument URIs, the "sim" object and the seed.
BenchConfig stored_config(const db::RunRecord& r) {
  const std::string where = "run " + std::to_string(r.id) + "'s stored configuration";
  json j;
  try {
    j = json::parse(r.config_json);
  } catch (const json::exception& e) {
    throw UsageError(where + ": malformed JSON: " + e.what());
  }
  BenchConfig c = bench_config_from_json(j, where);
  if (r.seed) c.sim.seed = *r.seed;
  return c;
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
  bool any_cycle = false;
  for (const auto& s : plan.steps)
    any_cycle = any_cycle || s.kind == sequencer::StepKind::power_cycle;
  if (!any_cycle || first_not_completed >= plan.steps.size()) return first_not_completed;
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
    throw UsageError(fmt::format(
        "run {}: its stored steps are not the plan of its stored recipe (a run recorded by "
        "another version of bench?); it cannot be resumed",
        run_id));
}

}  // namespace

int cmd_resume(const ResumeArgs& a) {
  if (!std::filesystem::exists(a.db)) throw UsageError(a.db + ": no such database");
  auto store = open_store(a.db);
  const auto r = store.run(a.run);
  if (!r) throw UsageError(fmt::format("run {}: no such run in {}", a.run, a.db));
  if (r->status != "interrupted") {
    std::string why =
        fmt::format("run {} is {}: only an interrupted run can be resumed", a.run, r->status);
    if (r->status == "running" && r->owner_pid)
      why += fmt::format(" (process {} is still running it)", *r->owner_pid);
    throw UsageError(why);
  }

  // The recipe the run was started with, not the file on disk, which may have changed since.
  const std::string source = fmt::format("run {}'s stored recipe", a.run);
  if (sha256_hex(r->recipe_text) != r->recipe_sha256)
    throw UsageError(source + " does not match its stored SHA-256: refusing to resume");
  sequencer::Plan plan;
  try {
    plan = sequencer::load_recipe_text(r->recipe_text, source);
  } catch (const sequencer::RecipeError& e) {
    throw UsageError(e.what());
  }
  const auto steps = store.steps(a.run);
  check_steps_match(plan, steps, a.run);
  std::size_t first_not_completed = 0;
  while (first_not_completed < steps.size() && steps[first_not_completed].status == "completed")
    ++first_not_completed;
  bool backed_up = false;
  const std::size_t from = resume_point(plan, first_not_completed, backed_up);

  BenchConfig config = a.config ? load_bench_config(a.config) : stored_config(*r);
  check_sim_speed(a.sim_speed, config.all_simulated());
  std::size_t resumption = 1;
  for (const auto& ev : store.events(a.run)) resumption += ev.kind == "resumed";
  if (config.all_simulated()) config.sim.seed = resumed_seed(config.sim.seed, resumption);

  install_stop_handlers();
  BenchInstruments bench;
  try {
    bench = make_instruments(config);
    const auto coil_id = bench.coil->identify();
    const auto mag_id = bench.magnetometer->identify();
    // A different sensor would mix two devices' data in one calibration.
    if (mag_id.model != r->mag_model || mag_id.serial != r->mag_serial)
      throw UsageError(
          fmt::format("the magnetometer identifies as {} {} but run {} was recorded with {} {}",
                      mag_id.model, mag_id.serial, a.run, r->mag_model, r->mag_serial));
    if (coil_id.serial != r->coil_serial)
      throw UsageError(fmt::format("the coil controller identifies as {} but run {} used {}",
                                   coil_id.serial, a.run, r->coil_serial));
  } catch (const instruments::InstrumentError& e) {
    std::cerr << "bench: cannot reach the instruments: " << e.what() << "\n";
    return kFault;
  }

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
  if (a.config) message += "; configuration from " + *a.config;
  if (config.all_simulated()) message += fmt::format("; simulation seed {}", config.sim.seed);

  db::RunLease lease = [&] {
    try {
      return store.resume_run(a.run, static_cast<int64_t>(getpid()), static_cast<int>(from),
                              message, now_iso());
    } catch (const db::DbError& e) {
      throw UsageError(e.what());  // another resume got there first
    }
  }();
  std::cerr << fmt::format("run {} ({}): {}, {} of {} steps to go\n", a.run, r->uuid, message,
                           plan.steps.size() - from, plan.steps.size());
  Execution e{store, a.run, lease, plan, bench, a.db, a.report_dir};
  e.first_step = from;
  e.yes = a.yes;
  e.quiet = a.quiet;
  e.sim_speed = a.sim_speed;
  return execute(e);
}

}  // namespace hb::bench
