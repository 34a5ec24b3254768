// libhb_central.so: the central store's side of the application, on libpq (the header
// hb/app/central_module.hpp says why it is a module).
#include "hb/app/central_module.hpp"

#include "hb/common/errors.hpp"
#include "hb/db/pg/central.hpp"

namespace hb::app {
namespace {

namespace pg = db::pg;

// The detail of a central store's DbError, which already names the (redacted) URI.
[[noreturn]] void rethrow_central(const db::DbError& e) {
  throw CentralStoreError("central store " + e.detail());
}

pg::CentralStore open_central(const std::string& uri, pg::CentralStore::Access access) {
  try {
    return pg::CentralStore::open(uri, access);
  } catch (const pg::UriError& e) {
    throw common::InputError(e.detail());
  } catch (const pg::MissingStoreError& e) {
    throw common::NotFoundError(e.detail());
  } catch (const db::DbError& e) {
    rethrow_central(e);
  }
}

std::string check_uri(const std::string& uri) {
  try {
    return pg::redact_uri(uri);
  } catch (const db::DbError& e) {
    throw common::InputError(e.detail());
  }
}

SyncSummary sync_runs(const std::string& db_path, const std::string& uri,
                      const std::string& station) {
  auto central = open_central(uri, pg::CentralStore::Access::write);
  SyncSummary s;
  s.target = central.display_uri();
  pg::SyncResult r;
  try {
    r = pg::sync_database(db_path, central, {station, {}});
  } catch (const db::DbError& e) {
    rethrow_central(e);
  }
  s.runs = r.runs;
  s.samples = r.samples;
  s.present = r.present;
  for (const auto& x : r.refused) s.refused.push_back({x.local_id, x.uuid, x.why});
  return s;
}

std::unique_ptr<db::RunReader> open_reader(const std::string& uri) {
  return std::make_unique<pg::CentralStore>(open_central(uri, pg::CentralStore::Access::read));
}

const central_module::Functions kFunctions{central_module::kVersion, check_uri, sync_runs,
                                           open_reader, pg::cancel_all_sessions};

}  // namespace
}  // namespace hb::app

extern "C" __attribute__((visibility("default"))) const hb::app::central_module::Functions*
hb_central_functions() {
  return &hb::app::kFunctions;
}
