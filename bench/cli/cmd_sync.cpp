// bench sync: the bench's finished runs into the fleet's central store; and the continuous
// sync that `bench run --sync-to` (or the configuration's station.sync_to) sets up.
#include <iostream>
#include <memory>

#include <fmt/format.h>

#include "cli.hpp"
#include "hb/app/central_sync.hpp"
#include "hb/common/errors.hpp"

namespace hb::cli {

namespace {

struct SyncArgs {
  std::optional<std::string> to;
  std::string db;
  std::optional<std::string> config;
};

int sync(const SyncArgs& a) {
  const app::Configuration config = app::load_configuration(a.config);
  const std::string uri = a.to ? *a.to : config.station.sync_to.value_or("");
  if (uri.empty())
    throw UsageError(
        "sync: give --to postgresql://USER@HOST:PORT/DB (or station.sync_to in the "
        "configuration)");
  auto store = app::open_existing_store(a.db, notice);
  const std::string station = app::station_id(store, config);
  const app::SyncSummary s = app::sync_runs(a.db, uri, station);
  std::cout << app::summary_line(s) << "\n";
  for (const auto& x : s.refused)
    std::cerr << fmt::format("bench: run {} ({}) refused: {}\n", x.run, x.uuid, x.why);
  if (!s.refused.empty())
    throw common::InputError(fmt::format(
        "{} run{} not synced: the central store keeps its own copy; nothing was overwritten",
        s.refused.size(), s.refused.size() == 1 ? "" : "s"));
  return kPassed;
}

}  // namespace

void add_sync_command(CLI::App& app, Commands& commands) {
  auto args = std::make_shared<SyncArgs>();
  auto* c = app.add_subcommand("sync",
                               "Push every finished run to the fleet's central store (PostgreSQL)");
  c->add_option("--to", args->to,
                "postgresql://USER@HOST:PORT/DB[?sslmode=require] (default: the "
                "configuration's station.sync_to); the password from PGPASSFILE, ~/.pgpass or "
                "PGPASSWORD");
  add_db_option(*c, args->db);
  c->add_option("--config", args->config, "Bench configuration file (JSON): the station id")
      ->envname("BENCH_CONFIG");
  commands.push_back({c, [args] { return sync(*args); }});
}

}  // namespace hb::cli
