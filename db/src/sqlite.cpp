#include "sqlite.hpp"

#include <utility>

namespace hb::db {

DbError::DbError(std::string operation, std::string detail, int code)
    : std::runtime_error("db: " + operation + ": " + detail),
      operation_(std::move(operation)),
      detail_(std::move(detail)),
      code_(code) {}

}  // namespace hb::db

namespace hb::db::detail {

void throw_sqlite(sqlite3* db, const char* operation, int rc) {
  // sqlite3_errmsg describes the most recent failure on this connection; fall back to the
  // generic text of the code when the connection itself could not be made.
  const char* msg = db != nullptr ? sqlite3_errmsg(db) : sqlite3_errstr(rc);
  throw DbError(operation, msg, db != nullptr ? sqlite3_extended_errcode(db) : rc);
}

Statement::Statement(sqlite3* db, std::string_view sql, const char* operation)
    : db_(db), operation_(operation) {
  // PERSISTENT: these statements live as long as the connection.
  int rc = sqlite3_prepare_v3(db, sql.data(), static_cast<int>(sql.size()),
                              SQLITE_PREPARE_PERSISTENT, &stmt_, nullptr);
  if (rc != SQLITE_OK) throw_sqlite(db, operation, rc);
}

Statement::Statement(Statement&& other) noexcept
    : db_(other.db_),
      stmt_(std::exchange(other.stmt_, nullptr)),
      operation_(other.operation_),
      next_param_(other.next_param_) {}

Statement::~Statement() { sqlite3_finalize(stmt_); }

Statement& Statement::bind(int64_t v) {
  int rc = sqlite3_bind_int64(stmt_, next_param_++, v);
  if (rc != SQLITE_OK) throw_sqlite(db_, operation_, rc);
  return *this;
}

Statement& Statement::bind(double v) {
  int rc = sqlite3_bind_double(stmt_, next_param_++, v);
  if (rc != SQLITE_OK) throw_sqlite(db_, operation_, rc);
  return *this;
}

Statement& Statement::bind(std::string_view v) {
  // Explicit length: text round-trips byte for byte, embedded NULs included.
  int rc =
      sqlite3_bind_text64(stmt_, next_param_++, v.data(), v.size(), SQLITE_TRANSIENT, SQLITE_UTF8);
  if (rc != SQLITE_OK) throw_sqlite(db_, operation_, rc);
  return *this;
}

Statement& Statement::bind(std::nullopt_t) {
  int rc = sqlite3_bind_null(stmt_, next_param_++);
  if (rc != SQLITE_OK) throw_sqlite(db_, operation_, rc);
  return *this;
}

Statement& Statement::bind(const std::optional<Vec3>& v) {
  if (v) return bind(*v);
  return bind(std::nullopt).bind(std::nullopt).bind(std::nullopt);
}

bool Statement::step() {
  int rc = sqlite3_step(stmt_);
  if (rc == SQLITE_ROW) return true;
  if (rc == SQLITE_DONE) return false;
  throw_sqlite(db_, operation_, rc);
}

int64_t Statement::run() {
  if (step()) throw DbError(operation_, "statement returned rows where none were expected");
  return sqlite3_changes64(db_);
}

void Statement::reset() {
  // The result of sqlite3_reset repeats the last step's error, already reported by step().
  sqlite3_reset(stmt_);
  sqlite3_clear_bindings(stmt_);
  next_param_ = 1;
}

std::string Row::text() {
  const auto* p = reinterpret_cast<const char*>(sqlite3_column_text(stmt_, col_));
  const int n = sqlite3_column_bytes(stmt_, col_);
  ++col_;
  return p != nullptr ? std::string(p, static_cast<std::size_t>(n)) : std::string();
}

std::optional<int64_t> Row::opt_integer() {
  if (next_is_null()) {
    ++col_;
    return std::nullopt;
  }
  return integer();
}

std::optional<double> Row::opt_real() {
  if (next_is_null()) {
    ++col_;
    return std::nullopt;
  }
  return real();
}

std::optional<std::string> Row::opt_text() {
  if (next_is_null()) {
    ++col_;
    return std::nullopt;
  }
  return text();
}

std::optional<Vec3> Row::opt_vec3() {
  // The schema's CHECKs keep the three components NULL together.
  if (next_is_null()) {
    col_ += 3;
    return std::nullopt;
  }
  return vec3();
}

void exec(sqlite3* db, const char* operation, const char* sql) {
  int rc = sqlite3_exec(db, sql, nullptr, nullptr, nullptr);
  if (rc != SQLITE_OK) throw_sqlite(db, operation, rc);
}

Transaction::Transaction(sqlite3* db, const char* operation)
    : db_(db), operation_(operation), nested_(sqlite3_get_autocommit(db) == 0) {
  exec(db_, operation_, nested_ ? "SAVEPOINT hb_call" : "BEGIN IMMEDIATE");
}

Transaction::~Transaction() {
  // After a failed COMMIT SQLite may already have rolled back; only roll back what is open.
  // Some failures (a full disk, an I/O error) roll back the whole enclosing transaction too.
  if (!done_ && sqlite3_get_autocommit(db_) == 0) {
    sqlite3_exec(db_, nested_ ? "ROLLBACK TO hb_call; RELEASE hb_call" : "ROLLBACK", nullptr,
                 nullptr, nullptr);
  }
}

void Transaction::commit() {
  exec(db_, operation_, nested_ ? "RELEASE hb_call" : "COMMIT");
  done_ = true;
}

}  // namespace hb::db::detail
