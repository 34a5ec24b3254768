#pragma once
// The bench's side of the fleet's central store (docs/fleet.md): which station it is, pushing
// its finished runs (`bench sync`, and after each run when a sync target is configured), and
// reading runs back from the central store by URI.
#include <cstdint>
#include <iosfwd>
#include <memory>
#include <optional>
#include <stdexcept>
#include <string>
#include <vector>

#include "hb/app/central_types.hpp"
#include "hb/app/configuration.hpp"
#include "hb/db/reader.hpp"
#include "hb/db/store.hpp"

namespace hb::app {

// postgresql:// or postgres://
bool is_central_uri(const std::string& name);
// Refuses, as an InputError, a URI that names no central store libpq could connect to; returns
// it as it may be shown (without its password). Nothing is connected to.
std::string check_central_uri(const std::string& uri);
// A store's name as messages may show it: a central store's URI without its password, a
// file's path as it is.
std::string store_name(const std::string& name);

// The station id this bench's runs are synced under: the configuration's `station.id` when it
// has one (stored into the database, so its own reports name it too), else the id the
// database generated for itself. InputError for an id that is not a plain name.
std::string station_id(db::Store& store, const Configuration& config);

// "synced N runs (M samples), K already present"
std::string summary_line(const SyncSummary& s);

// Pushes every finished run of the database at `db_path` (open in this process, so its
// migrations ran and its dead runs are marked interrupted) to the central
// store at `uri`, creating or migrating its schema. InputError for a malformed URI,
// CentralStoreError when the central store fails; runs it refuses (the same UUID with other
// content) are listed in the summary, never written. The bench's database is only read.
SyncSummary sync_runs(const std::string& db_path, const std::string& uri,
                      const std::string& station);

// Stops every central-store session of the process at once and refuses new ones (a sync in
// progress fails, saying so): for a program that is stopping. Nothing when no central store
// was ever named.
void cancel_central_work();

// The continuous sync after run `run_id` ended: like sync_runs, but it never throws. A failure
// or a refusal of this run is logged as a `sync_failed` event on it (so the next sync, which
// retries everything not yet synced, carries the record along) and told on `err`.
void sync_after_run(db::Store& store, const std::string& db_path, int64_t run_id,
                    const std::string& uri, const std::string& station, std::ostream* out,
                    std::ostream* err);

// The central store as a RunReader: InputError for a malformed URI, NotFoundError when nobody
// has synced to it yet, CentralStoreError when it cannot be read.
std::unique_ptr<db::RunReader> open_central_reader(const std::string& uri);

}  // namespace hb::app
