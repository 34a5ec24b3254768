#pragma once
// The fleet's central store: every bench's finished runs in one PostgreSQL database
// (docs/fleet.md). Runs are keyed by UUID and carry the station id of the bench they came
// from; a run's steps, fits, validations and events keep the ids they have in the bench's own
// database, so a report read from here names the same fits as one read on the bench. Samples
// are partitioned by the month of their run's start. The schema is created and migrated by
// this code and versioned like the SQLite one.
#include <cstdint>
#include <functional>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "hb/db/reader.hpp"
#include "hb/db/records.hpp"

namespace hb::db::pg {

// A name that is not a PostgreSQL URI libpq accepts: bad input, not a failure of the store.
class UriError : public DbError {
 public:
  using DbError::DbError;
};

// A database that holds no central store yet (nobody has synced to it), opened for reading.
class MissingStoreError : public DbError {
 public:
  using DbError::DbError;
};

// postgresql:// or postgres://: what names the central store where a database file is asked
// for. Inline, so the application can tell without loading libpq.
inline bool is_central_uri(const std::string& name) {
  return name.rfind("postgresql://", 0) == 0 || name.rfind("postgres://", 0) == 0;
}
// The URI as it may be shown and logged: the password left out, wherever the URI held it.
// A name libpq cannot parse is a UriError (its message redacted too).
std::string redact_uri(const std::string& uri);

// Ends what every central-store session of this process is doing (a statement in progress is
// cancelled by the server) and refuses new ones: for a program that is stopping and must not
// wait for a sync.
void cancel_all_sessions();

class CentralStore final : public RunReader {
 public:
  // The central schema version this code writes; a database at a higher one is refused.
  static int latest_schema_version();

  enum class Access {
    read,   // the schema must exist (MissingStoreError otherwise); nothing is written
    write,  // creates or migrates the schema first, in one transaction
  };
  // Connects with libpq: the password from the URI, PGPASSFILE/~/.pgpass or PGPASSWORD;
  // sslmode and every other URI parameter as libpq reads them. UriError for a malformed URI;
  // DbError (redacted) when the server cannot be reached or refuses.
  static CentralStore open(const std::string& uri, Access access);

  CentralStore(CentralStore&&) noexcept;
  CentralStore& operator=(CentralStore&&) noexcept;
  ~CentralStore() override;

  const std::string& display_uri() const;
  int schema_version();

  // RunReader. Run ids are the central store's own (a bench's run 1 and another bench's run
  // 1 are two runs here); RunRecord::station names the bench.
  std::optional<RunRecord> run(int64_t id) override;
  std::optional<RunRecord> run_by_uuid(const std::string& uuid) override;
  std::vector<RunRecord> runs(const std::optional<std::string>& dut_serial) override;
  std::optional<int64_t> latest_completed_run(
      const std::string& dut_serial, const std::optional<std::string>& purpose = std::nullopt,
      const std::optional<std::string>& recipe = std::nullopt) override;
  std::vector<RunSummary> run_summaries(const std::optional<std::string>& dut_serial,
                                        std::size_t limit) override;
  int64_t count_runs(const std::optional<std::string>& dut_serial) override;
  // Every bench's calibrations of the serial; HistoryRecord::station names each one's bench.
  std::vector<HistoryRecord> history(const std::string& dut_serial, const std::string& model,
                                     std::size_t limit) override;
  std::optional<CertificateRecord> certificate(int64_t run_id) override;
  std::vector<StepRecord> steps(int64_t run_id) override;
  std::vector<SampleRecord> samples(int64_t run_id, int idx) override;
  int64_t count_samples(int64_t run_id, bool valid_only) override;
  std::vector<EventRecord> events(int64_t run_id) override;
  std::optional<FitRecord> latest_fit(int64_t run_id, const std::string& model) override;
  std::vector<FitRecord> fits(int64_t run_id) override;
  std::optional<ValidationRecord> latest_validation(int64_t run_id,
                                                    const std::string& model) override;
  std::vector<ValidationRecord> validations(int64_t run_id) override;
  std::vector<CertificateLogRecord> certificate_log(int64_t run_id) override;

  struct Impl;
  Impl& impl() { return *impl_; }

 private:
  explicit CentralStore(std::unique_ptr<Impl> impl);
  std::unique_ptr<Impl> impl_;
};

// --- Sync: a bench's SQLite database into the central store ---

struct SyncRefusal {
  int64_t local_id = 0;  // the run's id in the bench's database
  std::string uuid;
  std::string why;  // "the central store holds a different run with this UUID: its steps differ"
};

struct SyncResult {
  int64_t runs = 0;     // stored or extended
  int64_t samples = 0;  // sample rows copied
  int64_t present = 0;  // already there, unchanged
  std::vector<SyncRefusal> refused;
  // Each stored run's local id, in the order committed.
  std::vector<int64_t> stored;
};

struct SyncOptions {
  std::string station;  // the bench's station id
  // Told after each run's transaction commits (local id); for progress.
  std::function<void(int64_t local_id)> committed;
};

// Pushes every finished run (any status but running) of the SQLite database at `sqlite_path`
// to `central`, one transaction per run, so a run is visible there only whole, and a sync
// killed at any moment and run again leaves each run exactly once. The bench's database is
// only read (one consistent snapshot). A run already present with the same content is
// counted as present; one whose central copy it extends (new fits, validations or events; an
// interrupted run since resumed) replaces it in one transaction; any other difference is a
// refusal, never an overwrite. DbError when either store fails (the runs committed so far
// stay committed).
SyncResult sync_database(const std::string& sqlite_path, CentralStore& central,
                         const SyncOptions& options);

}  // namespace hb::db::pg
