// bench sync: the bench's finished runs into the fleet's central store; and the continuous
// sync that `bench run --sync-to` (or the configuration's station.sync_to) sets up.
#include <iostream>
#include <memory>

#include <fmt/format.h>

#include "cli.hpp"
#include "hb/bench/errors.hpp"
#include "hb/bench/sync.hpp"

namespace hb::cli {

namespace {

struct SyncArgs {
  std::optional<std::string> to;
  std::string db;
  std::optional<std::string> config;
};

int sync(const SyncArgs& a) {
  const bench::BenchConfig config = bench::load_bench_config(a.config);
  const std::string uri = a.to ? *a.to : config.station.sync_to.value_or("");
  if (uri.empty())
    throw UsageError(
        "sync: give --to postgresql://USER@HOST:PORT/DB (or station.sync_to in the "
        "configuration)");
  auto store = bench::open_existing_store(a.db, notice);
  const std::string station = bench::station_id(store, config);
  const bench::SyncSummary s = bench::sync_runs(a.db, uri, station);
  std::cout << bench::summary_line(s) << "\n";
  for (const auto& x : s.refused)
    std::cerr << fmt::format("bench: run {} ({}) refused: {}\n", x.run, x.uuid, x.why);
  if (!s.refused.empty())
    throw bench::InputError(fmt::format(
        "{} run{} not synced: the central store keeps its own copy; nothing was overwritten",
        s.refused.size(), s.refused.size() == 1 ? "" : "s"));
  return kPassed;
}

}  // namespace

void set_sync_hook(bench::RunHooks& hooks, db::Store& store, const std::string& db_path,
                   const std::optional<std::string>& sync_to, const bench::BenchConfig& config) {
  const std::string uri = sync_to ? *sync_to : config.station.sync_to.value_or("");
  // The station id and the URI are settled before the run, so a bad one is refused with
  // nothing stored.
  const std::string station = bench::station_id(store, config);
  if (uri.empty()) return;
  bench::check_central_uri(uri);
  hooks.finished = [&store, db_path, uri, station](int64_t run_id) {
    bench::sync_after_run(store, db_path, run_id, uri, station, &std::cerr, &std::cerr);
  };
}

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
