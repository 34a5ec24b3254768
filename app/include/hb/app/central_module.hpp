#pragma once
// The part of the central store's support that needs libpq lives in a module of its own,
// libhb_central.so, loaded the first time a central store is named. libpq and the twenty
// libraries behind it (TLS, Kerberos, LDAP) take about a tenth of a simulated run's time to
// load, and a bench that never syncs has no use for them.
#include <memory>
#include <string>

#include "hb/app/central_types.hpp"
#include "hb/db/reader.hpp"

namespace hb::app::central_module {

// Bumped whenever Functions changes, so a stale module is refused rather than called.
inline constexpr int kVersion = 2;

// Each throws what the function of the same name in central_sync.hpp documents.
struct Functions {
  int version = kVersion;
  std::string (*check_uri)(const std::string& uri) = nullptr;
  SyncSummary (*sync_runs)(const std::string& db_path, const std::string& uri,
                           const std::string& station) = nullptr;
  std::unique_ptr<db::RunReader> (*open_reader)(const std::string& uri) = nullptr;
  void (*cancel_all)() = nullptr;
};

// The module's functions, loaded once per process: from the program's own folder (the build
// tree) or from ../lib/helmholtz-bench beside it (an installed bench). CentralStoreError
// when it is missing or of another version.
const Functions& functions();
// Whether functions() has loaded the module already (without loading it).
bool loaded();

// The module's one exported symbol.
inline constexpr const char* kEntryPoint = "hb_central_functions";
inline constexpr const char* kFileName = "libhb_central.so";

}  // namespace hb::app::central_module
