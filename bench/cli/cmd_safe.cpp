// bench safe: the coil system to its safe state, e.g. after a host was killed mid-run. A supply
// cage has no watchdog of its own, so this is what a person runs before touching it.
#include <cstdio>
#include <memory>

#include "cli.hpp"
#include "hb/app/instrument_factory.hpp"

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

}  // namespace

void add_safe_command(CLI::App& app, Commands& commands) {
  auto a = std::make_shared<SafeArgs>();
  auto* c = app.add_subcommand(
      "safe", "Bring the coil system to its safe state (supplies at 0 A and off) and leave it");
  c->add_option("--config", a->config, "Bench configuration file (JSON)")->envname("BENCH_CONFIG");
  add_db_option(*c, a->db);
  c->add_option("--coil", a->coil, "Coil system (default: the configuration's, else sim)");
  commands.push_back({c, [a] { return safe(*a); }});
}

}  // namespace hb::cli
