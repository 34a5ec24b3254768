#include "hb/db/store.hpp"

#include <sqlite3.h>

#include <algorithm>
#include <bit>
#include <cctype>
#include <cmath>
#include <filesystem>
#include <initializer_list>
#include <string_view>
#include <unordered_map>
#include <utility>

#include "lease_lock.hpp"
#include "schema.hpp"
#include "sqlite.hpp"

namespace hb::db {

using detail::Row;
using detail::Statement;
using detail::Transaction;
using detail::Use;

namespace {

// Long enough that a technician's sqlite3 session holding the write lock for a moment
// delays a write instead of failing it; short enough that a stuck lock still surfaces.
constexpr int kBusyTimeout_ms = 5000;

// A NULL in a REAL column that may hold a reading is the NaN SQLite could not store.
double real_or_nan(Row& r) {
  auto v = r.opt_real();
  return v ? *v : std::nan("");
}

Vec3 vec3_or_nan(Row& r) {
  Vec3 v;
  for (double& c : v) c = real_or_nan(r);
  return v;
}

std::optional<Vec3> opt_vec3_or_nan(Row& r) {
  std::array<std::optional<double>, 3> c{r.opt_real(), r.opt_real(), r.opt_real()};
  if (!c[0] && !c[1] && !c[2]) return std::nullopt;
  const double nan = std::nan("");
  return Vec3{c[0].value_or(nan), c[1].value_or(nan), c[2].value_or(nan)};
}

std::string step_name(int64_t run_id, int idx) {
  return "step " + std::to_string(idx) + " of run " + std::to_string(run_id);
}

// Column lists shared by the queries that read whole rows; each reader below takes the
// columns in exactly this order.
#define HB_RUN_COLUMNS                                                                        \
  "id, uuid, recipe_name, recipe_text, recipe_sha256, config_json, coil_model, coil_serial, " \
  "coil_firmware, mag_model, mag_serial, mag_firmware, dut_serial, operator, "                \
  "software_version, seed, started_at, ended_at, status, reason, owner_pid, lease_until"

RunRecord read_run(const Statement& s) {
  Row r(s);
  RunRecord run;
  run.id = r.integer();
  run.uuid = r.text();
  run.recipe_name = r.text();
  run.recipe_text = r.text();
  run.recipe_sha256 = r.text();
  run.config_json = r.text();
  run.coil_model = r.text();
  run.coil_serial = r.text();
  run.coil_firmware = r.text();
  run.mag_model = r.text();
  run.mag_serial = r.text();
  run.mag_firmware = r.text();
  run.dut_serial = r.text();
  run.operator_name = r.text();
  run.software_version = r.text();
  if (auto seed = r.opt_integer()) run.seed = std::bit_cast<uint64_t>(*seed);
  run.started_at = r.text();
  run.ended_at = r.opt_text();
  run.status = r.text();
  run.reason = r.opt_text();
  run.owner_pid = r.opt_integer();
  run.lease_until = r.opt_text();
  return run;
}

#define HB_STEP_COLUMNS                                                                \
  "id, run_id, idx, kind, role, label, source, field_x_nT, field_y_nT, field_z_nT, "   \
  "settle_s, samples_planned, tolerance_nT, session, limit_per_axis_nT, "              \
  "readback_start_x_nT, readback_start_y_nT, readback_start_z_nT, readback_end_x_nT, " \
  "readback_end_y_nT, readback_end_z_nT, status, started_at, ended_at, n_valid, n_invalid"

StepRecord read_step(const Statement& s) {
  Row r(s);
  StepRecord step;
  step.id = r.integer();
  step.run_id = r.integer();
  step.idx = static_cast<int>(r.integer());
  step.kind = r.text();
  step.role = r.text();
  step.label = r.text();
  step.source = r.text();
  step.field_nT = r.vec3();
  step.settle_s = r.real();
  step.samples_planned = r.integer();
  step.tolerance_nT = r.real();
  step.session = r.opt_integer();
  step.limit_per_axis_nT = r.opt_real();
  step.readback_start_nT = opt_vec3_or_nan(r);
  step.readback_end_nT = opt_vec3_or_nan(r);
  step.status = r.text();
  step.started_at = r.opt_text();
  step.ended_at = r.opt_text();
  step.n_valid = r.integer();
  step.n_invalid = r.integer();
  return step;
}

#define HB_FIT_COLUMNS                                                                   \
  "id, run_id, model, created_at, software_version, parameters_json, B0_x_nT, B0_y_nT, " \
  "B0_z_nT, b_x_nT, b_y_nT, b_z_nT, cond_A"

FitRecord read_fit(const Statement& s) {
  Row r(s);
  FitRecord fit;
  fit.id = r.integer();
  fit.run_id = r.integer();
  fit.model = r.text();
  fit.created_at = r.text();
  fit.software_version = r.text();
  fit.parameters_json = r.text();
  fit.B0_nT = vec3_or_nan(r);
  fit.b_nT = opt_vec3_or_nan(r);
  fit.cond_A = r.opt_real();
  return fit;
}

#define HB_VALIDATION_COLUMNS                                                             \
  "id, fit_id, run_id, model, created_at, limit_per_axis_nT, passed, max_axis_error_nT, " \
  "mean_modulus_nT, max_modulus_nT, vectors_json"

ValidationRecord read_validation(const Statement& s) {
  Row r(s);
  ValidationRecord v;
  v.id = r.integer();
  v.fit_id = r.integer();
  v.run_id = r.integer();
  v.model = r.text();
  v.created_at = r.text();
  v.limit_per_axis_nT = r.real();
  v.passed = r.boolean();
  v.max_axis_error_nT = real_or_nan(r);
  v.mean_modulus_nT = real_or_nan(r);
  v.max_modulus_nT = real_or_nan(r);
  v.vectors_json = r.text();
  return v;
}

}  // namespace

struct Store::Impl {
  sqlite3* db = nullptr;
  // Canonical, so every process names a run's lease file the same however it named the
  // database (a relative path, a symlink).
  std::string path;
  // Keyed by the SQL literal: each statement is prepared once per connection and reused.
  std::unordered_map<std::string_view, Statement> cache;

  Impl() = default;
  Impl(const Impl&) = delete;
  Impl& operator=(const Impl&) = delete;
  ~Impl() {
    cache.clear();  // statements before the connection they belong to
    sqlite3_close_v2(db);
  }

  Statement& stmt(const char* operation, std::string_view sql) {
    auto it = cache.find(sql);
    if (it == cache.end()) it = cache.emplace(sql, Statement(db, sql, operation)).first;
    return it->second;
  }

  struct StepRow {
    int64_t id;
    std::string status;
  };

  StepRow find_step(const char* op, int64_t run_id, int idx) {
    Use q(stmt(op, "SELECT id, status FROM steps WHERE run_id = ? AND idx = ?"), op);
    q->bind(run_id).bind(idx);
    if (!q->step()) throw DbError(op, "there is no " + step_name(run_id, idx));
    Row r(*q);
    StepRow row{r.integer(), ""};
    row.status = r.text();
    return row;
  }

  StepRow find_step_in(const char* op, int64_t run_id, int idx,
                       std::initializer_list<std::string_view> allowed) {
    StepRow row = find_step(op, run_id, idx);
    for (std::string_view s : allowed) {
      if (row.status == s) return row;
    }
    throw DbError(op, step_name(run_id, idx) + " is " + row.status);
  }

  void insert_samples(const char* op, int64_t step_id, const std::vector<SampleRecord>& samples) {
    Use q(stmt(op,
               "INSERT INTO samples (step_id, seq, t_s, x_nT, y_nT, z_nT, raw_x, raw_y, raw_z, "
               "valid) VALUES (?, ?, ?, ?, ?, ?, ?, ?, ?, ?)"),
          op);
    for (const SampleRecord& s : samples) {
      q->bind(step_id).bind(s.seq).bind(s.t_s).bind(s.field_nT);
      q->bind(static_cast<int64_t>(s.raw[0]))
          .bind(static_cast<int64_t>(s.raw[1]))
          .bind(static_cast<int64_t>(s.raw[2]));
      q->bind(s.valid).run();
      q->reset();
    }
  }

  // Ends a step and counts its samples from the table, not from what the caller passed,
  // so the counts always agree with a plain count(*) over samples.
  void end_step(const char* op, int64_t step_id, const char* status,
                const std::optional<Vec3>& readback_end_nT, const std::string& at) {
    Use q(stmt(op,
               "UPDATE steps SET status = ?, ended_at = ?, readback_end_x_nT = ?, "
               "readback_end_y_nT = ?, readback_end_z_nT = ?, "
               "n_valid = (SELECT count(*) FROM samples WHERE step_id = steps.id AND valid = 1), "
               "n_invalid = (SELECT count(*) FROM samples WHERE step_id = steps.id AND valid = 0) "
               "WHERE id = ?"),
          op);
    q->bind(status).bind(at).bind(readback_end_nT).bind(step_id).run();
  }

  void insert_event(const char* op, int64_t run_id, const std::string& kind,
                    const std::string& message, const std::string& at) {
    Use q(stmt(op, "INSERT INTO events (run_id, at, kind, message) VALUES (?, ?, ?, ?)"), op);
    q->bind(run_id).bind(at).bind(kind).bind(message).run();
  }

  int64_t insert_run(const char* op, const RunRecord& run) {
    Use q(stmt(op,
               "INSERT INTO runs (uuid, recipe_name, recipe_text, recipe_sha256, config_json, "
               "coil_model, coil_serial, coil_firmware, mag_model, mag_serial, mag_firmware, "
               "dut_serial, operator, software_version, seed, started_at, status, owner_pid, "
               "lease_until) "
               "VALUES (?, ?, ?, ?, ?, ?, ?, ?, ?, ?, ?, ?, ?, ?, ?, ?, 'running', ?, ?)"),
          op);
    q->bind(run.uuid).bind(run.recipe_name).bind(run.recipe_text).bind(run.recipe_sha256);
    q->bind(run.config_json).bind(run.coil_model).bind(run.coil_serial).bind(run.coil_firmware);
    q->bind(run.mag_model).bind(run.mag_serial).bind(run.mag_firmware).bind(run.dut_serial);
    q->bind(run.operator_name).bind(run.software_version);
    if (run.seed) {
      q->bind(std::bit_cast<int64_t>(*run.seed));
    } else {
      q->bind(std::nullopt);
    }
    q->bind(run.started_at).bind(run.owner_pid).bind(run.lease_until).run();
    return sqlite3_last_insert_rowid(db);
  }

  void insert_steps(const char* op, int64_t run_id, const std::vector<StepRecord>& steps) {
    Use q(stmt(op,
               "INSERT INTO steps (run_id, idx, kind, role, label, source, field_x_nT, "
               "field_y_nT, field_z_nT, settle_s, samples_planned, tolerance_nT, session, "
               "limit_per_axis_nT, status) "
               "VALUES (?, ?, ?, ?, ?, ?, ?, ?, ?, ?, ?, ?, ?, ?, 'pending')"),
          op);
    for (const StepRecord& s : steps) {
      q->bind(run_id).bind(s.idx).bind(s.kind).bind(s.role).bind(s.label).bind(s.source);
      q->bind(s.field_nT).bind(s.settle_s).bind(s.samples_planned).bind(s.tolerance_nT);
      q->bind(s.session).bind(s.limit_per_axis_nT).run();
      q->reset();
    }
  }

  std::optional<std::string> run_status(const char* op, int64_t run_id) {
    Use q(stmt(op, "SELECT status FROM runs WHERE id = ?"), op);
    q->bind(run_id);
    if (!q->step()) return std::nullopt;
    return Row(*q).text();
  }

  void reset_step_row(const char* op, int64_t step_id) {
    {
      Use del(stmt(op, "DELETE FROM samples WHERE step_id = ?"), op);
      del->bind(step_id).run();
    }
    Use q(stmt(op,
               "UPDATE steps SET status = 'pending', started_at = NULL, ended_at = NULL, "
               "readback_start_x_nT = NULL, readback_start_y_nT = NULL, "
               "readback_start_z_nT = NULL, readback_end_x_nT = NULL, "
               "readback_end_y_nT = NULL, readback_end_z_nT = NULL, "
               "n_valid = 0, n_invalid = 0 WHERE id = ?"),
          op);
    q->bind(step_id).run();
  }
};

Store::Store(std::unique_ptr<Impl> impl) : impl_(std::move(impl)) {}
Store::Store(Store&&) noexcept = default;
Store& Store::operator=(Store&&) noexcept = default;
Store::~Store() = default;

int Store::latest_schema_version() { return detail::migrations().back().version; }

Store Store::open(const std::string& path) {
  auto impl = std::make_unique<Impl>();
  constexpr const char* op = "open";
  try {
    int rc = sqlite3_open_v2(path.c_str(), &impl->db, SQLITE_OPEN_READWRITE | SQLITE_OPEN_CREATE,
                             nullptr);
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
    detail::migrate(impl->db);
    std::error_code ec;
    const auto canonical = std::filesystem::canonical(path, ec);
    impl->path = ec ? path : canonical.string();
  } catch (const DbError& e) {
    throw DbError(e.operation(), path + ": " + e.detail(), e.code());
  }
  return Store(std::move(impl));
}

int Store::schema_version() { return detail::file_version(impl_->db, "schema_version"); }

int64_t Store::create_run(const RunRecord& run) { return impl_->insert_run("create_run", run); }

void Store::finish_run(int64_t run_id, const std::string& status, const std::string& reason,
                       const std::string& ended_at) {
  constexpr const char* op = "finish_run";
  if (status == "running") throw DbError(op, "a run cannot finish as running");
  Use q(impl_->stmt(op, "UPDATE runs SET status = ?, reason = ?, ended_at = ? WHERE id = ?"), op);
  // No reason is NULL, so `WHERE reason IS NULL` finds the runs that ended cleanly.
  q->bind(status);
  if (reason.empty()) {
    q->bind(std::nullopt);
  } else {
    q->bind(reason);
  }
  if (q->bind(ended_at).bind(run_id).run() == 0) {
    throw DbError(op, "there is no run " + std::to_string(run_id));
  }
}

void Store::add_event(int64_t run_id, const std::string& kind, const std::string& message,
                      const std::string& at) {
  impl_->insert_event("add_event", run_id, kind, message, at);
}

void Store::insert_planned_steps(int64_t run_id, const std::vector<StepRecord>& steps) {
  constexpr const char* op = "insert_planned_steps";
  Transaction tx(impl_->db, op);
  impl_->insert_steps(op, run_id, steps);
  tx.commit();
}

void Store::start_step(int64_t run_id, int idx, std::optional<Vec3> readback_start_nT,
                       const std::string& at) {
  constexpr const char* op = "start_step";
  Transaction tx(impl_->db, op);
  const auto step = impl_->find_step_in(op, run_id, idx, {"pending"});
  {
    Use q(impl_->stmt(op,
                      "UPDATE steps SET status = 'running', started_at = ?, "
                      "readback_start_x_nT = ?, readback_start_y_nT = ?, readback_start_z_nT = ? "
                      "WHERE id = ?"),
          op);
    q->bind(at).bind(readback_start_nT).bind(step.id).run();
  }
  tx.commit();
}

void Store::append_samples(int64_t run_id, int idx, const std::vector<SampleRecord>& samples) {
  constexpr const char* op = "append_samples";
  Transaction tx(impl_->db, op);
  const auto step = impl_->find_step_in(op, run_id, idx, {"running"});
  impl_->insert_samples(op, step.id, samples);
  tx.commit();
}

void Store::complete_step(int64_t run_id, int idx, const std::vector<SampleRecord>& last_samples,
                          std::optional<Vec3> readback_end_nT, const std::string& at) {
  constexpr const char* op = "complete_step";
  Transaction tx(impl_->db, op);
  const auto step = impl_->find_step_in(op, run_id, idx, {"running"});
  impl_->insert_samples(op, step.id, last_samples);
  impl_->end_step(op, step.id, "completed", readback_end_nT, at);
  tx.commit();
}

void Store::fail_step(int64_t run_id, int idx, const std::string& reason, const std::string& at) {
  constexpr const char* op = "fail_step";
  Transaction tx(impl_->db, op);
  // A step may fail before it started, e.g. when the coil refuses the commanded field.
  const auto step = impl_->find_step_in(op, run_id, idx, {"pending", "running"});
  impl_->end_step(op, step.id, "failed", std::nullopt, at);
  impl_->insert_event(op, run_id, "step_failed", "step " + std::to_string(idx) + ": " + reason, at);
  tx.commit();
}

void Store::reset_step(int64_t run_id, int idx) {
  constexpr const char* op = "reset_step";
  Transaction tx(impl_->db, op);
  const auto step = impl_->find_step(op, run_id, idx);
  impl_->reset_step_row(op, step.id);
  tx.commit();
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
  StartedRun started{0, RunLease(attempt.fd, lease_file(run.uuid))};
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
      lease.emplace(RunLease(attempt.fd, lease_file(r.uuid)));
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
  if (r->status != "interrupted")
    throw DbError(op, "run " + std::to_string(run_id) + " is " + r->status + ", not interrupted");
  auto attempt = detail::try_lock(lease_file(r->uuid), true, op);
  if (attempt.outcome != detail::LockAttempt::Outcome::taken)
    throw DbError(op, "the lease of run " + std::to_string(run_id) + " is held by another process");
  RunLease lease(attempt.fd, lease_file(r->uuid));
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

int64_t Store::add_fit(const FitRecord& fit) {
  constexpr const char* op = "add_fit";
  Use q(impl_->stmt(op,
                    "INSERT INTO fits (run_id, model, created_at, software_version, "
                    "parameters_json, B0_x_nT, B0_y_nT, B0_z_nT, b_x_nT, b_y_nT, b_z_nT, cond_A) "
                    "VALUES (?, ?, ?, ?, ?, ?, ?, ?, ?, ?, ?, ?)"),
        op);
  q->bind(fit.run_id).bind(fit.model).bind(fit.created_at).bind(fit.software_version);
  q->bind(fit.parameters_json).bind(fit.B0_nT).bind(fit.b_nT).bind(fit.cond_A).run();
  return sqlite3_last_insert_rowid(impl_->db);
}

int64_t Store::add_validation(const ValidationRecord& v) {
  constexpr const char* op = "add_validation";
  Use q(impl_->stmt(op,
                    "INSERT INTO validations (fit_id, run_id, model, created_at, "
                    "limit_per_axis_nT, passed, max_axis_error_nT, mean_modulus_nT, "
                    "max_modulus_nT, vectors_json) VALUES (?, ?, ?, ?, ?, ?, ?, ?, ?, ?)"),
        op);
  q->bind(v.fit_id).bind(v.run_id).bind(v.model).bind(v.created_at).bind(v.limit_per_axis_nT);
  q->bind(v.passed).bind(v.max_axis_error_nT).bind(v.mean_modulus_nT).bind(v.max_modulus_nT);
  q->bind(v.vectors_json).run();
  return sqlite3_last_insert_rowid(impl_->db);
}

std::optional<RunRecord> Store::run(int64_t id) {
  constexpr const char* op = "run";
  Use q(impl_->stmt(op, "SELECT " HB_RUN_COLUMNS " FROM runs WHERE id = ?"), op);
  q->bind(id);
  if (!q->step()) return std::nullopt;
  return read_run(*q);
}

std::optional<RunRecord> Store::run_by_uuid(const std::string& uuid) {
  constexpr const char* op = "run_by_uuid";
  Use q(impl_->stmt(op, "SELECT " HB_RUN_COLUMNS " FROM runs WHERE uuid = ?"), op);
  q->bind(uuid);
  if (!q->step()) return std::nullopt;
  return read_run(*q);
}

std::vector<RunRecord> Store::runs(const std::optional<std::string>& dut_serial) {
  constexpr const char* op = "runs";
  Use q(impl_->stmt(op, "SELECT " HB_RUN_COLUMNS " FROM runs WHERE ?1 IS NULL OR dut_serial = ?1"
                        " ORDER BY started_at DESC, id DESC"),
        op);
  q->bind(dut_serial);
  std::vector<RunRecord> out;
  while (q->step()) out.push_back(read_run(*q));
  return out;
}

std::optional<int64_t> Store::latest_completed_run(const std::string& dut_serial) {
  constexpr const char* op = "latest_completed_run";
  Use q(impl_->stmt(op,
                    "SELECT id FROM runs WHERE dut_serial = ? AND status = 'completed' "
                    "ORDER BY started_at DESC, id DESC LIMIT 1"),
        op);
  q->bind(dut_serial);
  if (!q->step()) return std::nullopt;
  return Row(*q).integer();
}

std::vector<StepRecord> Store::steps(int64_t run_id) {
  constexpr const char* op = "steps";
  Use q(impl_->stmt(op, "SELECT " HB_STEP_COLUMNS " FROM steps WHERE run_id = ? ORDER BY idx"), op);
  q->bind(run_id);
  std::vector<StepRecord> out;
  while (q->step()) out.push_back(read_step(*q));
  return out;
}

std::vector<SampleRecord> Store::samples(int64_t run_id, int idx) {
  constexpr const char* op = "samples";
  Use q(impl_->stmt(op,
                    "SELECT s.seq, s.t_s, s.x_nT, s.y_nT, s.z_nT, s.raw_x, s.raw_y, s.raw_z, "
                    "s.valid FROM samples s JOIN steps st ON st.id = s.step_id "
                    "WHERE st.run_id = ? AND st.idx = ? ORDER BY s.seq"),
        op);
  q->bind(run_id).bind(idx);
  std::vector<SampleRecord> out;
  while (q->step()) {
    Row r(*q);
    SampleRecord s;
    s.seq = r.integer();
    s.t_s = r.real();
    s.field_nT = vec3_or_nan(r);
    for (int32_t& c : s.raw) c = static_cast<int32_t>(r.integer());
    s.valid = r.boolean();
    out.push_back(s);
  }
  return out;
}

int64_t Store::count_samples(int64_t run_id, bool valid_only) {
  constexpr const char* op = "count_samples";
  Use q(impl_->stmt(op,
                    "SELECT count(*) FROM samples s JOIN steps st ON st.id = s.step_id "
                    "WHERE st.run_id = ? AND (? = 0 OR s.valid = 1)"),
        op);
  q->bind(run_id).bind(valid_only);
  q->step();
  return Row(*q).integer();
}

std::vector<EventRecord> Store::events(int64_t run_id) {
  constexpr const char* op = "events";
  Use q(impl_->stmt(op,
                    "SELECT id, run_id, at, kind, message FROM events WHERE run_id = ? "
                    "ORDER BY id"),
        op);
  q->bind(run_id);
  std::vector<EventRecord> out;
  while (q->step()) {
    Row r(*q);
    EventRecord e;
    e.id = r.integer();
    e.run_id = r.integer();
    e.at = r.text();
    e.kind = r.text();
    e.message = r.text();
    out.push_back(std::move(e));
  }
  return out;
}

std::optional<FitRecord> Store::latest_fit(int64_t run_id, const std::string& model) {
  constexpr const char* op = "latest_fit";
  Use q(impl_->stmt(op, "SELECT " HB_FIT_COLUMNS
                        " FROM fits WHERE run_id = ? AND model = ? ORDER BY id DESC LIMIT 1"),
        op);
  q->bind(run_id).bind(model);
  if (!q->step()) return std::nullopt;
  return read_fit(*q);
}

std::vector<FitRecord> Store::fits(int64_t run_id) {
  constexpr const char* op = "fits";
  Use q(impl_->stmt(op, "SELECT " HB_FIT_COLUMNS " FROM fits WHERE run_id = ? ORDER BY id"), op);
  q->bind(run_id);
  std::vector<FitRecord> out;
  while (q->step()) out.push_back(read_fit(*q));
  return out;
}

std::optional<ValidationRecord> Store::latest_validation(int64_t run_id, const std::string& model) {
  constexpr const char* op = "latest_validation";
  Use q(impl_->stmt(op, "SELECT " HB_VALIDATION_COLUMNS
                        " FROM validations WHERE run_id = ? AND model = ? "
                        "ORDER BY id DESC LIMIT 1"),
        op);
  q->bind(run_id).bind(model);
  if (!q->step()) return std::nullopt;
  return read_validation(*q);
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
