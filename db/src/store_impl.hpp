#pragma once
// The store's connection and what its parts share: the prepared-statement cache, the row
// writers every transaction uses, and the row readers. Internal to db/.
#include <sqlite3.h>

#include <algorithm>
#include <bit>
#include <cctype>
#include <cmath>
#include <filesystem>
#include <initializer_list>
#include <string>
#include <string_view>
#include <unordered_map>
#include <utility>
#include <vector>

#include "hb/db/store.hpp"
#include "sqlite.hpp"

namespace hb::db {

using detail::Row;
using detail::Statement;
using detail::Transaction;
using detail::Use;

namespace detail {

// Long enough that a technician's sqlite3 session holding the write lock for a moment
// delays a write instead of failing it; short enough that a stuck lock still surfaces.
inline constexpr int kBusyTimeout_ms = 5000;

std::string step_name(int64_t run_id, int idx);
// A NULL in a REAL column that may hold a reading is the NaN SQLite could not store.
double real_or_nan(Row& r);
Vec3 vec3_or_nan(Row& r);
std::optional<Vec3> opt_vec3_or_nan(Row& r);

// Column lists shared by the queries that read whole rows; each reader takes the columns in
// exactly this order.
#define HB_RUN_COLUMNS                                                                        \
  "id, uuid, recipe_name, recipe_text, recipe_sha256, config_json, coil_model, coil_serial, " \
  "coil_firmware, mag_model, mag_serial, mag_firmware, dut_serial, operator, "                \
  "software_version, seed, started_at, ended_at, status, reason, owner_pid, lease_until, "    \
  "purpose, customer, (SELECT value FROM station WHERE key = 'id')"
#define HB_STEP_COLUMNS                                                                      \
  "id, run_id, idx, kind, role, label, source, field_x_nT, field_y_nT, field_z_nT, "         \
  "settle_s, samples_planned, tolerance_nT, session, limit_per_axis_nT, "                    \
  "readback_start_x_nT, readback_start_y_nT, readback_start_z_nT, readback_end_x_nT, "       \
  "readback_end_y_nT, readback_end_z_nT, status, started_at, ended_at, n_valid, n_invalid, " \
  "power_session"
#define HB_FIT_COLUMNS                                                                   \
  "id, run_id, model, created_at, software_version, parameters_json, B0_x_nT, B0_y_nT, " \
  "B0_z_nT, b_x_nT, b_y_nT, b_z_nT, cond_A"
#define HB_VALIDATION_COLUMNS                                                             \
  "id, fit_id, run_id, model, created_at, limit_per_axis_nT, passed, max_axis_error_nT, " \
  "mean_modulus_nT, max_modulus_nT, vectors_json, decision_rule, decision"

RunRecord read_run(const Statement& s);
StepRecord read_step(const Statement& s);
FitRecord read_fit(const Statement& s);
ValidationRecord read_validation(const Statement& s);

}  // namespace detail

using detail::kBusyTimeout_ms;
using detail::read_fit;
using detail::read_run;
using detail::read_step;
using detail::read_validation;
using detail::step_name;
using detail::vec3_or_nan;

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

  // A dwell's samples go kSamplesPerInsert rows to a statement (the rest one by one): a
  // statement's own cost (its foreign-key and statement-journal bookkeeping) is then paid once
  // for many rows. The rows are inserted in order either way.
  static constexpr std::size_t kSamplesPerInsert = 50;
  static constexpr std::string_view kInsertSample =
      "INSERT INTO samples (step_id, seq, t_s, x_nT, y_nT, z_nT, raw_x, raw_y, raw_z, valid) "
      "VALUES (?, ?, ?, ?, ?, ?, ?, ?, ?, ?)";
  static std::string_view insert_samples_sql() {
    static const std::string sql = [] {
      std::string s(kInsertSample);
      for (std::size_t k = 1; k < kSamplesPerInsert; ++k) s += ", (?, ?, ?, ?, ?, ?, ?, ?, ?, ?)";
      return s;
    }();
    return sql;
  }

  static void bind_sample(Statement& q, int64_t step_id, const SampleRecord& s) {
    q.bind(step_id).bind(s.seq).bind(s.t_s).bind(s.field_nT);
    q.bind(static_cast<int64_t>(s.raw[0]))
        .bind(static_cast<int64_t>(s.raw[1]))
        .bind(static_cast<int64_t>(s.raw[2]));
    q.bind(s.valid);
  }

  void insert_samples(const char* op, int64_t step_id, const std::vector<SampleRecord>& samples) {
    std::size_t k = 0;
    if (samples.size() >= kSamplesPerInsert) {
      Use many(stmt(op, insert_samples_sql()), op);
      while (samples.size() - k >= kSamplesPerInsert) {
        for (const std::size_t end = k + kSamplesPerInsert; k < end; ++k)
          bind_sample(*many, step_id, samples[k]);
        many->run();
        many->reset();
      }
    }
    if (k == samples.size()) return;
    Use one(stmt(op, kInsertSample), op);
    for (; k < samples.size(); ++k) {
      bind_sample(*one, step_id, samples[k]);
      one->run();
      one->reset();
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
                    const std::string& message, const std::string& at,
                    std::optional<double> value = std::nullopt) {
    Use q(stmt(op, "INSERT INTO events (run_id, at, kind, message, value) VALUES (?, ?, ?, ?, ?)"),
          op);
    q->bind(run_id).bind(at).bind(kind).bind(message).bind(value).run();
  }

  int64_t insert_run(const char* op, const RunRecord& run) {
    Use q(stmt(op,
               "INSERT INTO runs (uuid, recipe_name, recipe_text, recipe_sha256, config_json, "
               "coil_model, coil_serial, coil_firmware, mag_model, mag_serial, mag_firmware, "
               "dut_serial, operator, software_version, seed, started_at, status, owner_pid, "
               "lease_until, purpose, customer) "
               "VALUES (?, ?, ?, ?, ?, ?, ?, ?, ?, ?, ?, ?, ?, ?, ?, ?, 'running', ?, ?, ?, ?)"),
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
    q->bind(run.started_at).bind(run.owner_pid).bind(run.lease_until);
    q->bind(run.purpose).bind(run.customer).run();
    return sqlite3_last_insert_rowid(db);
  }

  void insert_steps(const char* op, int64_t run_id, const std::vector<StepRecord>& steps) {
    Use q(stmt(op,
               "INSERT INTO steps (run_id, idx, kind, role, label, source, field_x_nT, "
               "field_y_nT, field_z_nT, settle_s, samples_planned, tolerance_nT, session, "
               "limit_per_axis_nT, power_session, status) "
               "VALUES (?, ?, ?, ?, ?, ?, ?, ?, ?, ?, ?, ?, ?, ?, ?, 'pending')"),
          op);
    for (const StepRecord& s : steps) {
      q->bind(run_id).bind(s.idx).bind(s.kind).bind(s.role).bind(s.label).bind(s.source);
      q->bind(s.field_nT).bind(s.settle_s).bind(s.samples_planned).bind(s.tolerance_nT);
      q->bind(s.session).bind(s.limit_per_axis_nT).bind(s.power_session).run();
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

}  // namespace hb::db
