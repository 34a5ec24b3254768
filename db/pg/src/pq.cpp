#include "pq.hpp"

#include "hb/db/pg/central.hpp"

#include <algorithm>
#include <atomic>
#include <charconv>
#include <cmath>
#include <cstdlib>
#include <mutex>
#include <vector>

namespace hb::db::pg {

namespace {

// The connections of the process, so that a stopping program can cancel what they do.
std::mutex g_connections_mutex;
std::vector<detail::Conn*> g_connections;
std::atomic<bool> g_cancelled{false};

}  // namespace

void cancel_all_sessions() {
  g_cancelled = true;
  std::lock_guard lock(g_connections_mutex);
  for (detail::Conn* c : g_connections) c->cancel();
}

}  // namespace hb::db::pg

namespace hb::db::pg::detail {

bool sessions_cancelled() { return g_cancelled; }

void Conn::cancel() {
  // PQcancel is made to be called while another thread waits in the connection.
  char why[256];
  if (cancel_) PQcancel(cancel_, why, sizeof why);
}

int64_t Result::integer(int row, int col) const {
  const auto t = text(row, col);
  int64_t v = 0;
  const auto [end, ec] = std::from_chars(t.data(), t.data() + t.size(), v);
  if (ec != std::errc() || end != t.data() + t.size())
    throw DbError("read", "the central store returned '" + std::string(t) + "' for an integer");
  return v;
}

double Result::real(int row, int col) const {
  if (null(row, col)) return std::nan("");
  // strtod, not from_chars: the server writes "NaN" and "Infinity", which from_chars refuses.
  const std::string t(text(row, col));
  char* end = nullptr;
  const double v = std::strtod(t.c_str(), &end);
  if (end != t.c_str() + t.size())
    throw DbError("read", "the central store returned '" + t + "' for a number");
  return v;
}

Conn::Conn(const std::string& uri, std::string display, std::vector<std::string> secrets)
    : display_(std::move(display)), secrets_(std::move(secrets)) {
  // Defaults the URI may override (later keywords win, and the URI is expanded last): a
  // central store that does not answer must not hang a bench for minutes, and a connection
  // cut without a FIN must be noticed.
  const char* keywords[] = {"connect_timeout",
                            "keepalives_idle",
                            "keepalives_interval",
                            "keepalives_count",
                            "application_name",
                            "dbname",
                            nullptr};
  const char* values[] = {"10", "30", "10", "3", "helmholtz-bench", uri.c_str(), nullptr};
  c_ = PQconnectdbParams(keywords, values, 1);
  if (c_ == nullptr) throw DbError("connect", display_ + ": out of memory");
  if (PQstatus(c_) != CONNECTION_OK) {
    const std::string why = scrub(PQerrorMessage(c_));
    PQfinish(c_);
    c_ = nullptr;
    std::string trimmed = why;
    while (!trimmed.empty() && (trimmed.back() == '\n' || trimmed.back() == ' '))
      trimmed.pop_back();
    throw DbError("connect", display_ + ": cannot connect: " + trimmed);
  }
  {
    std::lock_guard lock(g_connections_mutex);
    cancel_ = PQgetCancel(c_);
    g_connections.push_back(this);
  }
  // Only the server's own notices would reach stderr otherwise ("relation exists, skipping").
  PQsetNoticeProcessor(
      c_, [](void*, const char*) {}, nullptr);
  // Without limits a statement waits as long as another session holds a lock (a LOCK TABLE
  // left open, a long migration), and the bench with it. Set only where nothing else did: the
  // URI's options (`?options=-c%20lock_timeout%3D1min`), PGOPTIONS, or the server's own
  // configuration for this database or role win.
  Result unset = check("connect", PQexec(c_,
                                         "SELECT name FROM pg_settings WHERE source = 'default' "
                                         "AND name IN ('lock_timeout', 'statement_timeout')"));
  for (int i = 0; i < unset.rows(); ++i) {
    const std::string name(unset.text(i, 0));
    exec("connect", "SELECT set_config($1, $2, false)",
         Params().add(name).add(name == "lock_timeout" ? kDefaultLockTimeout
                                                       : kDefaultStatementTimeout));
  }
}

Conn::~Conn() {
  {
    std::lock_guard lock(g_connections_mutex);
    std::erase(g_connections, this);
    if (cancel_) PQfreeCancel(cancel_);
  }
  if (c_) PQfinish(c_);
}

std::string Conn::scrub(std::string message) const {
  for (const auto& s : secrets_) {
    if (s.empty()) continue;
    for (auto at = message.find(s); at != std::string::npos; at = message.find(s, at + 3))
      message.replace(at, s.size(), "***");
  }
  return message;
}

void Conn::fail(const char* op, const std::string& why, const PGresult* r) const {
  std::string text = scrub(why);
  while (!text.empty() && (text.back() == '\n' || text.back() == ' ')) text.pop_back();
  std::string state;
  if (r) {
    if (const char* s = PQresultErrorField(r, PG_DIAG_SQLSTATE)) state = s;
  }
  // A limit that ended the wait says which, and how to change it.
  if (g_cancelled) {
    text += ": stopped, the program is shutting down";
  } else if (state == kLockNotAvailable || state == kQueryCanceled) {
    const char* setting = state == kLockNotAvailable ? "lock_timeout" : "statement_timeout";
    text +=
        std::string(": gave up waiting (") +
        (state == kLockNotAvailable ? "another session holds a lock on the central store's tables"
                                    : "the statement ran longer than allowed") +
        "; the URI's options=-c " + setting + "=... sets the limit)";
  }
  throw PgError(op, display_ + ": " + text, state);
}

Result Conn::check(const char* op, PGresult* r) {
  Result res(r);
  // A cancel that came between two statements ends the next one too.
  if (g_cancelled) fail(op, "cancelled", r);
  const auto status = PQresultStatus(r);
  if (status == PGRES_COMMAND_OK || status == PGRES_TUPLES_OK || status == PGRES_COPY_IN)
    return res;
  fail(op, r ? PQresultErrorMessage(r) : PQerrorMessage(c_), r);
}

namespace {

struct ParamArrays {
  std::vector<const char*> values;
  explicit ParamArrays(const Params& p) {
    for (const auto& v : p.values()) values.push_back(v ? v->c_str() : nullptr);
  }
  int n() const { return static_cast<int>(values.size()); }
  const char* const* data() const { return values.empty() ? nullptr : values.data(); }
};

}  // namespace

Result Conn::exec(const char* op, const std::string& sql, const Params& params) {
  // Without parameters, the simple protocol: it runs scripts of several statements (the
  // migrations).
  if (params.values().empty()) return check(op, PQexec(c_, sql.c_str()));
  const ParamArrays a(params);
  return check(op, PQexecParams(c_, sql.c_str(), a.n(), nullptr, a.data(), nullptr, nullptr, 0));
}

Result Conn::prepared(const char* op, const char* name, const char* sql, const Params& params) {
  if (!prepared_.contains(name)) {
    check(op, PQprepare(c_, name, sql, 0, nullptr));
    prepared_.insert(name);
  }
  const ParamArrays a(params);
  return check(op, PQexecPrepared(c_, name, a.n(), a.data(), nullptr, nullptr, 0));
}

void Conn::copy_begin(const char* op, const std::string& copy_sql) {
  Result r = check(op, PQexec(c_, copy_sql.c_str()));
  if (PQresultStatus(r.get()) != PGRES_COPY_IN) fail(op, "COPY did not start");
}

void Conn::copy_put(const char* op, std::string_view data) {
  if (data.empty()) return;
  if (PQputCopyData(c_, data.data(), static_cast<int>(data.size())) != 1)
    fail(op, PQerrorMessage(c_));
}

void Conn::copy_end(const char* op) {
  if (PQputCopyEnd(c_, nullptr) != 1) fail(op, PQerrorMessage(c_));
  // Every result is read before an error is raised, so the connection is idle again for the
  // rollback that follows.
  std::optional<Result> failed;
  for (PGresult* r = PQgetResult(c_); r != nullptr; r = PQgetResult(c_)) {
    Result res(r);
    if (PQresultStatus(r) != PGRES_COMMAND_OK && !failed) failed.emplace(std::move(res));
  }
  if (failed) fail(op, PQresultErrorMessage(failed->get()), failed->get());
}

Tx::Tx(Conn& c, const char* op) : c_(c), op_(op) { c_.exec(op, "BEGIN"); }

Tx::~Tx() {
  if (done_) return;
  // A connection that broke cannot roll back, and needs not: the server has already ended
  // the transaction.
  if (PQstatus(c_.get()) == CONNECTION_OK) PQclear(PQexec(c_.get(), "ROLLBACK"));
}

void Tx::commit() {
  c_.exec(op_, "COMMIT");
  done_ = true;
}

void append_copy_text(std::string& out, std::string_view s) {
  for (char ch : s) {
    switch (ch) {
      case '\\':
        out += "\\\\";
        break;
      case '\t':
        out += "\\t";
        break;
      case '\n':
        out += "\\n";
        break;
      case '\r':
        out += "\\r";
        break;
      default:
        out += ch;
    }
  }
}

}  // namespace hb::db::pg::detail
