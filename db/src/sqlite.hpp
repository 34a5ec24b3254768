#pragma once
// Small RAII wrappers over the sqlite3 C API, private to db/. Values only ever reach SQL
// through bind(); SQL text is always a constant.
#include <sqlite3.h>

#include <cstdint>
#include <optional>
#include <string>
#include <string_view>

#include "hb/db/store.hpp"

namespace hb::db::detail {

[[noreturn]] void throw_sqlite(sqlite3* db, const char* operation, int rc);

// One prepared statement. Parameters bind in order, from the first `?`; reset() rewinds
// both the statement and the parameter position so a statement is reused, not re-prepared.
class Statement {
 public:
  Statement(sqlite3* db, std::string_view sql, const char* operation);
  Statement(Statement&& other) noexcept;
  Statement& operator=(Statement&&) = delete;
  Statement(const Statement&) = delete;
  Statement& operator=(const Statement&) = delete;
  ~Statement();

  Statement& bind(int64_t v);
  Statement& bind(int v) { return bind(static_cast<int64_t>(v)); }
  Statement& bind(bool v) { return bind(static_cast<int64_t>(v ? 1 : 0)); }
  Statement& bind(double v);
  Statement& bind(std::string_view v);
  Statement& bind(const std::string& v) { return bind(std::string_view(v)); }
  Statement& bind(const char* v) { return bind(std::string_view(v)); }
  Statement& bind(std::nullopt_t);
  Statement& bind(const Vec3& v) { return bind(v[0]).bind(v[1]).bind(v[2]); }
  Statement& bind(const std::optional<Vec3>& v);
  template <typename T>
  Statement& bind(const std::optional<T>& v) {
    return v ? bind(*v) : bind(std::nullopt);
  }

  // True while a row is available; false when done. Throws DbError on any failure.
  bool step();
  // Steps a statement that must not return rows and reports the rows it changed.
  int64_t run();
  void reset();

  sqlite3_stmt* get() const { return stmt_; }
  // The store operation named in errors; a cached statement serves several.
  void set_operation(const char* operation) { operation_ = operation; }

 private:
  sqlite3* db_;
  sqlite3_stmt* stmt_ = nullptr;
  const char* operation_;
  int next_param_ = 1;
};

// Resets a statement when the scope that used it ends, also on an exception, so a cached
// statement never holds a read lock or a half-bound parameter set.
class Use {
 public:
  Use(Statement& s, const char* operation) : s_(s) { s_.set_operation(operation); }
  Use(const Use&) = delete;
  Use& operator=(const Use&) = delete;
  ~Use() { s_.reset(); }
  Statement* operator->() { return &s_; }
  Statement& operator*() { return s_; }

 private:
  Statement& s_;
};

// Reads the columns of the current row in order.
class Row {
 public:
  explicit Row(const Statement& s) : stmt_(s.get()) {}
  int64_t integer() { return sqlite3_column_int64(stmt_, col_++); }
  double real() { return sqlite3_column_double(stmt_, col_++); }
  bool boolean() { return integer() != 0; }
  std::string text();
  Vec3 vec3() {
    Vec3 v;
    for (double& c : v) c = real();
    return v;
  }
  std::optional<int64_t> opt_integer();
  std::optional<double> opt_real();
  std::optional<std::string> opt_text();
  std::optional<Vec3> opt_vec3();

 private:
  bool next_is_null() const { return sqlite3_column_type(stmt_, col_) == SQLITE_NULL; }
  sqlite3_stmt* stmt_;
  int col_ = 0;
};

// BEGIN IMMEDIATE: takes the write lock up front so the busy timeout applies to it; a
// deferred transaction that upgrades later could fail with SQLITE_BUSY at once. Inside a
// transaction already open (a batch, Store::begin_batch) it is a savepoint instead, so the
// call still applies fully or not at all, and its commit is the batch's.
class Transaction {
 public:
  Transaction(sqlite3* db, const char* operation);
  Transaction(const Transaction&) = delete;
  Transaction& operator=(const Transaction&) = delete;
  ~Transaction();
  void commit();

 private:
  sqlite3* db_;
  const char* operation_;
  bool nested_ = false;
  bool done_ = false;
};

// Runs constant SQL (pragmas, migration scripts) that binds no values.
void exec(sqlite3* db, const char* operation, const char* sql);

}  // namespace hb::db::detail
