// The supply cage's own commands. bench safe: the coil system to its safe state, e.g. after a
// host was killed mid-run (a supply cage has no watchdog of its own, so this is what a person
// runs before touching it). bench calibrate-coils: K and B_ambient measured with the reference.
#include <cstdio>
#include <fstream>
#include <memory>

#include "cli.hpp"
#include "hb/app/coil_system.hpp"
#include "hb/app/instrument_factory.hpp"
#include "hb/common/errors.hpp"

namespace hb::cli {

namespace {

struct SafeArgs {
  std::optional<std::string> config;
  std::string db;
  std::optional<std::string> coil;
};

int safe(const SafeArgs& a) {
  auto config = app::load_configuration(a.config);
  app::override_instruments(config, a.coil, std::nullopt, std::nullopt);
  std::printf("%s\n", app::make_safe(config, a.db).c_str());
  return kPassed;
}

struct CalibrateArgs {
  std::optional<std::string> config;
  std::string db;
  std::optional<std::string> out;
  app::CoilSweepOptions sweep;
};

int calibrate(const CalibrateArgs& a) {
  const auto config = app::load_configuration(a.config);
  const auto result = app::calibrate_coil_system(config, a.db, a.sweep);
  const std::string text = result.dump(2) + "\n";
  std::fputs(text.c_str(), stdout);
  if (a.out) {
    std::ofstream f(*a.out);
    f << common::Json{{"cage", result["cage"]}}.dump(2) << "\n";
    if (!f) throw common::InputError("--out " + *a.out + ": cannot write");
  }
  return kPassed;
}

}  // namespace

void add_safe_command(CLI::App& app, Commands& commands) {
  auto a = std::make_shared<SafeArgs>();
  auto* c = app.add_subcommand(
      "safe", "Bring the coil system to its safe state (supplies at 0 A and off) and leave it");
  c->add_option("--config", a->config, "Bench configuration file (JSON)")->envname("BENCH_CONFIG");
  add_db_option(*c, a->db);
  c->add_option("--coil", a->coil, "Coil system (default: the configuration's, else sim)");
  commands.push_back({c, [a] { return safe(*a); }});

  auto k = std::make_shared<CalibrateArgs>();
  auto* cc = app.add_subcommand(
      "calibrate-coils",
      "Measure a supply cage's K and ambient field with its reference magnetometer");
  cc->add_option("--config", k->config, "Bench configuration file (JSON)")->envname("BENCH_CONFIG");
  add_db_option(*cc, k->db);
  cc->add_option("--max-current", k->sweep.max_current_A, "Each axis from -A to +A")
      ->capture_default_str();
  cc->add_option("--levels", k->sweep.levels, "Current levels per axis (at least 21)")
      ->capture_default_str();
  cc->add_option("--settle", k->sweep.settle_s, "Seconds waited at each level")
      ->capture_default_str();
  cc->add_option("--samples", k->sweep.samples, "Reference readings averaged per level")
      ->capture_default_str();
  cc->add_option("--out", k->out, "Also write the configuration's cage object to this JSON file");
  commands.push_back({cc, [k] { return calibrate(*k); }});
}

}  // namespace hb::cli
