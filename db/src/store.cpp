// Opening the store, the lifecycle of a run (lease, start, interruption, resumption) and
// the file's integrity.
#include <filesystem>

#include "lease_lock.hpp"
#include "schema.hpp"
#include "store_impl.hpp"

namespace hb::db {

Store::Store(std::unique_ptr<Impl> impl) : impl_(std::move(impl)) {}
Store::Store(Store&&) noexcept = default;
Store& Store::operator=(Store&&) noexcept = default;
Store::~Store() = default;

int Store::latest_schema_version() { return detail::migrations().back().version; }

namespace {

// Once per process, before its first connection: no page cache is handed a bulk of pages up
// front. The schema's CHECK (x IN (...)) constraints open a transient table for every row a
// statement writes to runs or steps, each with its own page cache: SQLite's default of 20
// pages allocated and touched for each of them cost more than the writes themselves.
void configure_sqlite() {
  static const bool configured = [] {
    // SQLITE_MISUSE when SQLite was already initialised (another user in this process): the
    // default then stays, which is only slower.
    // Without memory statistics, which nothing here reads, SQLite takes no global lock
    // around each of its allocations.
    return sqlite3_config(SQLITE_CONFIG_PAGECACHE, nullptr, 0, 0) == SQLITE_OK &&
           sqlite3_config(SQLITE_CONFIG_MEMSTATUS, 0) == SQLITE_OK;
  }();
  (void)configured;
}

}  // namespace

Store Store::open_read_only(const std::string& path) {
  configure_sqlite();
  auto impl = std::make_unique<Impl>();
  constexpr const char* op = "open";
  try {
    // Without transactions in a WAL file, everything is in the file itself, which is then read
    // as it is (immutable: no lock, no -wal or -shm file). Otherwise SQLite keeps the WAL's
    // index in memory when the locking mode is exclusive before the first read
    // (sqlite.org/wal.html, section 8), though it may still need to make the -wal file.
    std::error_code ec;
    const auto wal_size = std::filesystem::file_size(path + "-wal", ec);
    const bool whole = ec || wal_size == 0;
    std::string uri = "file:";
    for (const char c : path) {
      if (c == '%' || c == '?' || c == '#') {
        constexpr const char* kHex = "0123456789abcdef";
        const auto b = static_cast<unsigned char>(c);
        uri += {'%', kHex[b >> 4], kHex[b & 0xf]};
      } else {
        uri += c;
      }
    }
    if (whole) uri += "?immutable=1";
    int rc = sqlite3_open_v2(uri.c_str(), &impl->db,
                             SQLITE_OPEN_READONLY | SQLITE_OPEN_NOMUTEX | SQLITE_OPEN_URI, nullptr);
    if (impl->db == nullptr) throw DbError(op, sqlite3_errstr(rc), rc);
    sqlite3_extended_result_codes(impl->db, 1);
    if (rc != SQLITE_OK) detail::throw_sqlite(impl->db, op, rc);
    sqlite3_busy_timeout(impl->db, kBusyTimeout_ms);
    if (!whole) detail::exec(impl->db, op, "PRAGMA locking_mode = EXCLUSIVE");
    const int version = detail::file_version(impl->db, op);
    const int known = detail::migrations().back().version;
    if (version != known)
      throw DbError(op, "the file has schema version " + std::to_string(version) + ", not " +
                            std::to_string(known) + ", and cannot be migrated without writing");
    impl->path = path;
  } catch (const DbError& e) {
    throw DbError(e.operation(), path + ": " + e.detail(), e.code());
  }
  return Store(std::move(impl));
}

Store Store::open(const std::string& path) {
  configure_sqlite();
  auto impl = std::make_unique<Impl>();
  constexpr const char* op = "open";
  try {
    // NOMUTEX: a Store is used by one thread at a time (store.hpp), so SQLite need not lock
    // the connection around each of the many calls a run makes (a bind, a column).
    int rc =
        sqlite3_open_v2(path.c_str(), &impl->db,
                        SQLITE_OPEN_READWRITE | SQLITE_OPEN_CREATE | SQLITE_OPEN_NOMUTEX, nullptr);
    if (impl->db == nullptr) throw DbError(op, sqlite3_errstr(rc), rc);
    sqlite3_extended_result_codes(impl->db, 1);
    if (rc != SQLITE_OK) detail::throw_sqlite(impl->db, op, rc);
    sqlite3_busy_timeout(impl->db, kBusyTimeout_ms);

    // WAL lets readers run beside the single writer; the mode persists in the file.
    {
      Statement wal(impl->db, "PRAGMA journal_mode = WAL", op);
      if (!wal.step() || Row(wal).text() != "wal") {
        throw DbError(op, "the file cannot be put in WAL mode");
      }
    }
    detail::exec(impl->db, op, "PRAGMA foreign_keys = ON");
    {
      Statement fk(impl->db, "PRAGMA foreign_keys", op);
      if (!fk.step() || Row(fk).integer() != 1) {
        throw DbError(op, "this SQLite does not enforce foreign keys");
      }
    }
    // In WAL mode NORMAL loses no committed data on a crash of the program, only possibly
    // the last transactions on a power loss, and never corrupts the file.
    detail::exec(impl->db, op, "PRAGMA synchronous = NORMAL");
    // Every write of the store is a savepoint inside a batch of a virtual run, and a
    // savepoint journals each page it changes. In a file, that doubled the writes of a run;
    // in memory it costs a run's changed pages at most, and it is only ever needed to undo
    // a failed call, never after a crash.
    detail::exec(impl->db, op, "PRAGMA temp_store = MEMORY");
    detail::migrate(impl->db);
    std::error_code ec;
    const auto canonical = std::filesystem::canonical(path, ec);
    impl->path = ec ? path : canonical.string();
  } catch (const DbError& e) {
    throw DbError(e.operation(), path + ": " + e.detail(), e.code());
  }
  return Store(std::move(impl));
}

std::string Store::lease_file(const std::string& uuid) const {
  // The uuid becomes part of a file name: nothing that could leave the folder.
  const bool plain = !uuid.empty() && std::all_of(uuid.begin(), uuid.end(), [](char c) {
    return std::isalnum(static_cast<unsigned char>(c)) || c == '-' || c == '_';
  });
  if (!plain) throw DbError("lease_file", "run uuid '" + uuid + "' is not a plain name");
  return impl_->path + ".run-" + uuid + ".lock";
}

Store::StartedRun Store::start_run(const RunRecord& run, const std::vector<StepRecord>& steps) {
  constexpr const char* op = "start_run";
  auto attempt = detail::try_lock(lease_file(run.uuid), true, op);
  if (attempt.outcome != detail::LockAttempt::Outcome::taken)
    throw DbError(op, "the lease of run " + run.uuid + " is held by another process");
  StartedRun started{0, RunLease(std::move(*attempt.lock))};
  try {
    Transaction tx(impl_->db, op);
    started.id = impl_->insert_run(op, run);
    impl_->insert_steps(op, started.id, steps);
    tx.commit();
  } catch (...) {
    started.lease.release_and_remove();
    throw;
  }
  return started;
}

std::vector<RunRecord> Store::interrupt_dead_runs(const std::string& at) {
  constexpr const char* op = "interrupt_dead_runs";
  std::vector<RunRecord> running;
  {
    Use q(impl_->stmt(op, "SELECT " HB_RUN_COLUMNS " FROM runs WHERE status = 'running'"), op);
    while (q->step()) running.push_back(read_run(*q));
  }
  std::vector<int64_t> interrupted;
  for (const RunRecord& r : running) {
    auto attempt = detail::try_lock(lease_file(r.uuid), false, op);
    if (attempt.outcome == detail::LockAttempt::Outcome::held_elsewhere) continue;  // alive
    std::optional<RunLease> lease;
    if (attempt.outcome == detail::LockAttempt::Outcome::taken)
      lease.emplace(RunLease(std::move(*attempt.lock)));
    Transaction tx(impl_->db, op);
    // Read again under the write lock: the owner may have finished since the list was read.
    if (impl_->run_status(op, r.id) != "running") continue;
    const std::string reason =
        "process died" + (r.owner_pid ? " (pid " + std::to_string(*r.owner_pid) + ")" : "");
    {
      Use q(impl_->stmt(op,
                        "UPDATE runs SET status = 'interrupted', reason = ?, ended_at = ? "
                        "WHERE id = ?"),
            op);
      q->bind(reason).bind(at).bind(r.id).run();
    }
    impl_->insert_event(op, r.id, "interrupted", reason, at);
    // Inside the transaction: a resume, which takes the lease in its own transaction, can
    // never meet the old file.
    if (lease) lease->release_and_remove();
    tx.commit();
    interrupted.push_back(r.id);
  }
  std::vector<RunRecord> out;
  for (int64_t id : interrupted)
    if (auto r = run(id)) out.push_back(std::move(*r));
  return out;
}

RunLease Store::resume_run(int64_t run_id, int64_t owner_pid, int redo_from,
                           const std::string& message, const std::string& at) {
  constexpr const char* op = "resume_run";
  Transaction tx(impl_->db, op);
  const auto r = run(run_id);
  if (!r) throw DbError(op, "there is no run " + std::to_string(run_id));
  if (r->status != RunStatus::interrupted)
    throw DbError(op, "run " + std::to_string(run_id) + " is " + common::to_string(r->status) +
                          ", not interrupted");
  auto attempt = detail::try_lock(lease_file(r->uuid), true, op);
  if (attempt.outcome != detail::LockAttempt::Outcome::taken)
    throw DbError(op, "the lease of run " + std::to_string(run_id) + " is held by another process");
  RunLease lease(std::move(*attempt.lock));
  {
    Use q(impl_->stmt(op,
                      "UPDATE runs SET status = 'running', reason = NULL, ended_at = NULL, "
                      "owner_pid = ? WHERE id = ?"),
          op);
    q->bind(owner_pid).bind(run_id).run();
  }
  std::vector<int64_t> redo;
  {
    Use q(impl_->stmt(op,
                      "SELECT id FROM steps WHERE run_id = ? AND idx >= ? AND status <> 'pending'"),
          op);
    q->bind(run_id).bind(redo_from);
    while (q->step()) redo.push_back(Row(*q).integer());
  }
  for (int64_t step_id : redo) impl_->reset_step_row(op, step_id);
  impl_->insert_event(op, run_id, "resumed", message, at);
  tx.commit();
  return lease;
}

std::string Store::integrity_check() {
  constexpr const char* op = "integrity_check";
  std::string report;
  {
    Use q(impl_->stmt(op, "PRAGMA integrity_check"), op);
    while (q->step()) {
      std::string line = Row(*q).text();
      if (line == "ok") continue;
      report += (report.empty() ? "" : "\n") + line;
    }
  }
  {
    Use q(impl_->stmt(op, "PRAGMA foreign_key_check"), op);
    while (q->step()) {
      Row r(*q);
      std::string table = r.text();
      const int64_t rowid = r.integer();
      std::string parent = r.text();
      report += (report.empty() ? "" : "\n") + table + " row " + std::to_string(rowid) +
                ": no matching row in " + parent;
    }
  }
  return report.empty() ? "ok" : report;
}

}  // namespace hb::db
