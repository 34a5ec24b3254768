#include "hb/app/central_sync.hpp"

#include <ostream>

#include <fmt/format.h>

#include "hb/app/central_module.hpp"
#include "hb/app/files.hpp"
#include "hb/common/errors.hpp"
#include "hb/db/pg/central.hpp"

namespace hb::app {

bool is_central_uri(const std::string& name) { return db::pg::is_central_uri(name); }

std::string check_central_uri(const std::string& uri) {
  return central_module::functions().check_uri(uri);
}

std::string store_name(const std::string& name) {
  if (!is_central_uri(name)) return name;
  try {
    return central_module::functions().check_uri(name);
  } catch (const std::exception&) {
    return "the central store";  // unparseable, or no module to parse it: nothing is shown
  }
}

std::string station_id(db::Store& store, const Configuration& config) {
  if (!config.station.id.empty()) {
    try {
      store.set_station_id(config.station.id);
    } catch (const db::DbError& e) {
      throw common::InputError(config.source + ": station.id: " + e.detail());
    }
  }
  return store.station_id();
}

std::string summary_line(const SyncSummary& s) {
  return fmt::format("synced {} run{} ({} samples), {} already present", s.runs,
                     s.runs == 1 ? "" : "s", s.samples, s.present);
}

SyncSummary sync_runs(const std::string& db_path, const std::string& uri,
                      const std::string& station) {
  return central_module::functions().sync_runs(db_path, uri, station);
}

void sync_after_run(db::Store& store, const std::string& db_path, int64_t run_id,
                    const std::string& uri, const std::string& station, std::ostream* out,
                    std::ostream* err) {
  std::string failure;
  try {
    const SyncSummary s = sync_runs(db_path, uri, station);
    if (out) *out << summary_line(s) << " to " << s.target << "\n";
    for (const auto& x : s.refused) {
      if (err) *err << fmt::format("bench: run {} ({}) was not synced: {}\n", x.run, x.uuid, x.why);
      if (x.run == run_id) failure = "refused: " + x.why;
    }
  } catch (const std::exception& e) {
    // InputError (a malformed URI), CentralStoreError, or the bench database itself: the
    // messages hold no password (the URI is redacted before anything is said about it).
    failure = e.what();
  }
  if (failure.empty()) return;
  const std::string target = store_name(uri);
  const std::string message =
      "sync to " + target + " failed: " + failure + "; the next sync retries it";
  if (err) *err << "bench: run " << run_id << ": " << message << "\n";
  try {
    store.add_event(run_id, common::EventKind::sync_failed, message, now_iso());
  } catch (const db::DbError& e) {
    if (err)
      *err << "bench: run " << run_id << ": cannot log the failed sync: " << e.what() << "\n";
  }
}

void cancel_central_work() {
  if (central_module::loaded()) central_module::functions().cancel_all();
}

std::unique_ptr<db::RunReader> open_central_reader(const std::string& uri) {
  return central_module::functions().open_reader(uri);
}

}  // namespace hb::app
