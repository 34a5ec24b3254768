#pragma once
// Small RAII wrappers over libpq, private to the central store. Values reach SQL only as
// parameters or COPY data; SQL text is built from constants and column names of our own
// schema. Every error message passes through the connection's scrubber, so a password given
// in the URI never appears in one.
#include <libpq-fe.h>

#include <cstdint>
#include <optional>
#include <string>
#include <string_view>
#include <unordered_set>
#include <vector>

#include "hb/db/records.hpp"

namespace hb::db::pg::detail {

// The SQLSTATE of a unique violation: another sync stored the same run first.
inline constexpr std::string_view kUniqueViolation = "23505";
// A statement ended by lock_timeout, and by statement_timeout (or a cancel request).
inline constexpr std::string_view kLockNotAvailable = "55P03";
inline constexpr std::string_view kQueryCanceled = "57014";
// What the central store's sessions wait at most, unless the URI, PGOPTIONS or the server
// say otherwise: a lock another session holds, and one statement (the COPY of a long run's
// samples included, which takes seconds).
inline constexpr const char* kDefaultLockTimeout = "10s";
inline constexpr const char* kDefaultStatementTimeout = "5min";

// A DbError with the server's SQLSTATE, so a caller can tell a lost race from a failure.
class PgError : public DbError {
 public:
  PgError(std::string operation, std::string detail, std::string sqlstate)
      : DbError(std::move(operation), std::move(detail)), sqlstate_(std::move(sqlstate)) {}
  const std::string& sqlstate() const { return sqlstate_; }

 private:
  std::string sqlstate_;
};

class Result {
 public:
  explicit Result(PGresult* r) : r_(r) {}
  Result(Result&& o) noexcept : r_(o.r_) { o.r_ = nullptr; }
  Result& operator=(Result&&) = delete;
  Result(const Result&) = delete;
  Result& operator=(const Result&) = delete;
  ~Result() { PQclear(r_); }

  int rows() const { return PQntuples(r_); }
  bool null(int row, int col) const { return PQgetisnull(r_, row, col) != 0; }
  std::string_view text(int row, int col) const {
    return {PQgetvalue(r_, row, col), static_cast<std::size_t>(PQgetlength(r_, row, col))};
  }
  int64_t integer(int row, int col) const;
  double real(int row, int col) const;  // NULL reads as NaN, as the SQLite store reads it
  PGresult* get() const { return r_; }

 private:
  PGresult* r_;
};

// Parameters in order, as text (the server casts them to the column's type); nullopt is NULL.
class Params {
 public:
  Params& add(std::optional<std::string> v) {
    values_.push_back(std::move(v));
    return *this;
  }
  Params& add(int64_t v) { return add(std::to_string(v)); }
  Params& add(const char* v) { return add(std::string(v)); }
  const std::vector<std::optional<std::string>>& values() const { return values_; }

 private:
  std::vector<std::optional<std::string>> values_;
};

class Conn {
 public:
  // `display` is the URI as it may be shown; `secrets` are scrubbed from every message.
  Conn(const std::string& uri, std::string display, std::vector<std::string> secrets);
  Conn(Conn&&) = delete;
  Conn(const Conn&) = delete;
  Conn& operator=(const Conn&) = delete;
  ~Conn();

  // Commands and queries; a failure is a PgError naming `op` and the server's reason.
  Result exec(const char* op, const std::string& sql, const Params& params = {});
  // The same through a statement prepared once per connection under `name`.
  Result prepared(const char* op, const char* name, const char* sql, const Params& params = {});
  // COPY ... FROM STDIN: begin, any number of put() calls, then end().
  void copy_begin(const char* op, const std::string& copy_sql);
  void copy_put(const char* op, std::string_view data);
  void copy_end(const char* op);

  std::string scrub(std::string message) const;
  // Asks the server to cancel the statement in progress (thread-safe).
  void cancel();
  const std::string& display() const { return display_; }
  PGconn* get() const { return c_; }

 private:
  [[noreturn]] void fail(const char* op, const std::string& why, const PGresult* r = nullptr) const;
  Result check(const char* op, PGresult* r);

  PGconn* c_ = nullptr;
  PGcancel* cancel_ = nullptr;  // for cancel_all_sessions, from another thread
  std::string display_;
  std::vector<std::string> secrets_;
  std::unordered_set<std::string> prepared_;
};

// Whether cancel_all_sessions was called: every statement then fails at once.
bool sessions_cancelled();

// One transaction on a connection; rolled back unless committed (also on an exception).
class Tx {
 public:
  Tx(Conn& c, const char* op);
  Tx(const Tx&) = delete;
  Tx& operator=(const Tx&) = delete;
  ~Tx();
  void commit();

 private:
  Conn& c_;
  const char* op_;
  bool done_ = false;
};

// COPY text format: a field with its backslash, tab, newline and carriage return escaped.
void append_copy_text(std::string& out, std::string_view s);

}  // namespace hb::db::pg::detail
