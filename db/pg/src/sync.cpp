// A bench's SQLite database into the central store: every finished run, one transaction per
// run, samples through COPY (docs/fleet.md).
//
// Rows are copied by column name, as SQLite holds them, so the tables below are the whole of
// what a new synced table or column needs: a column of the same name in the central schema
// (a migration there), and for a new table one line in kTables.
#include <openssl/evp.h>
#include <sqlite3.h>

#include <array>
#include <charconv>
#include <cmath>
#include <map>
#include <memory>
#include <string>
#include <vector>

#include "central_impl.hpp"

namespace hb::db::pg {

using detail::Conn;
using detail::Params;
using detail::Result;
using detail::Tx;

namespace {

// --- The tables of a run ---

// record: written while the run runs and final with it (only a resume of an interrupted run
// rewrites them). annotation: append-only after the run (re-analysis adds fits and
// validations, a failed sync or a resume adds events); a later sync may add their new rows.
enum class Part { record, annotation };

struct Table {
  const char* name;    // the central table, and the digest's name
  const char* select;  // the run's rows in SQLite, in a stable order; ?1 is its local id
  Part part;
  const char* drop;  // a SQLite column the central table does not keep, or nullptr
};

// In the order rows are written (a validation needs its fit); deleted in reverse. `run_id`
// is replaced by the central id. A certificate is issued once the run has completed, so a run
// synced in between gains it later, as it would a fit.
constexpr std::array<Table, 6> kTables{{
    {"steps", "SELECT * FROM steps WHERE run_id = ?1 ORDER BY idx", Part::record, "id"},
    {"fits", "SELECT * FROM fits WHERE run_id = ?1 ORDER BY id", Part::annotation, nullptr},
    {"validations", "SELECT * FROM validations WHERE run_id = ?1 ORDER BY id", Part::annotation,
     nullptr},
    {"events", "SELECT * FROM events WHERE run_id = ?1 ORDER BY id", Part::annotation, nullptr},
    {"certificates", "SELECT * FROM certificates WHERE run_id = ?1 ORDER BY sequence",
     Part::annotation, nullptr},
    {"certificate_log", "SELECT * FROM certificate_log WHERE run_id = ?1 ORDER BY id",
     Part::annotation, nullptr},
}};

// Samples are keyed by step index centrally (a bench's step row ids mean nothing elsewhere).
constexpr const char* kSamplesSelect =
    "SELECT st.idx, s.seq, s.t_s, s.x_nT, s.y_nT, s.z_nT, s.raw_x, s.raw_y, s.raw_z, s.valid "
    "FROM samples s JOIN steps st ON st.id = s.step_id WHERE st.run_id = ?1 "
    "ORDER BY st.idx, s.seq";
constexpr const char* kSamplesCopy =
    "COPY samples (run_id, month, step_idx, seq, t_s, x_nT, y_nT, z_nT, raw_x, raw_y, raw_z, "
    "valid) FROM STDIN";

// What names a run, beyond its UUID: a run whose central copy differs in these is another run.
constexpr std::array<const char*, 6> kIdentity{"uuid",       "started_at",  "recipe_sha256",
                                               "dut_serial", "coil_serial", "mag_serial"};

// --- SQLite, read-only ---

[[noreturn]] void sqlite_fail(sqlite3* db, const std::string& path, const char* what) {
  throw DbError("sync", path + ": " + what + ": " + sqlite3_errmsg(db));
}

class Local {
 public:
  explicit Local(const std::string& path) : path_(path) {
    if (sqlite3_open_v2(path.c_str(), &db_, SQLITE_OPEN_READONLY, nullptr) != SQLITE_OK) {
      const std::string why = db_ ? sqlite3_errmsg(db_) : "out of memory";
      sqlite3_close_v2(db_);
      throw DbError("sync", path + ": cannot open the bench database: " + why);
    }
    sqlite3_busy_timeout(db_, 5000);
    // One snapshot for the whole sync: a run that ends meanwhile is taken by the next sync.
    exec("BEGIN");
  }
  Local(const Local&) = delete;
  Local& operator=(const Local&) = delete;
  ~Local() {
    stmts_.clear();
    sqlite3_exec(db_, "COMMIT", nullptr, nullptr, nullptr);
    sqlite3_close_v2(db_);
  }

  void exec(const char* sql) {
    if (sqlite3_exec(db_, sql, nullptr, nullptr, nullptr) != SQLITE_OK)
      sqlite_fail(db_, path_, "cannot read it");
  }

  // A statement prepared once and reset for each use, bound to `run`.
  sqlite3_stmt* query(const char* sql, int64_t run) {
    auto it = stmts_.find(sql);
    if (it == stmts_.end()) {
      sqlite3_stmt* s = nullptr;
      if (sqlite3_prepare_v2(db_, sql, -1, &s, nullptr) != SQLITE_OK)
        sqlite_fail(db_, path_, "cannot read it");
      it = stmts_.emplace(sql, Stmt(s, &sqlite3_finalize)).first;
    }
    sqlite3_stmt* s = it->second.get();
    sqlite3_reset(s);
    sqlite3_clear_bindings(s);
    if (sqlite3_bind_parameter_count(s) > 0) sqlite3_bind_int64(s, 1, run);
    return s;
  }

  bool step(sqlite3_stmt* s) {
    const int rc = sqlite3_step(s);
    if (rc == SQLITE_ROW) return true;
    if (rc == SQLITE_DONE) return false;
    sqlite_fail(db_, path_, "cannot read it");
  }

 private:
  using Stmt = std::unique_ptr<sqlite3_stmt, int (*)(sqlite3_stmt*)>;
  std::string path_;
  sqlite3* db_ = nullptr;
  std::map<std::string, Stmt> stmts_;
};

// A value as COPY's text format writes it (without the NULL marker), exact: integers in
// decimal, reals in the shortest form that reads back to the same double.
void append_value(std::string& out, sqlite3_stmt* s, int col) {
  char buf[32];
  switch (sqlite3_column_type(s, col)) {
    case SQLITE_INTEGER: {
      const auto r = std::to_chars(buf, buf + sizeof buf, sqlite3_column_int64(s, col));
      out.append(buf, r.ptr);
      return;
    }
    case SQLITE_FLOAT: {
      const double v = sqlite3_column_double(s, col);
      if (std::isnan(v)) {
        out += "NaN";
      } else if (std::isinf(v)) {
        out += v > 0 ? "Infinity" : "-Infinity";
      } else {
        const auto r = std::to_chars(buf, buf + sizeof buf, v);
        out.append(buf, r.ptr);
      }
      return;
    }
    case SQLITE_TEXT:
      detail::append_copy_text(out, {reinterpret_cast<const char*>(sqlite3_column_text(s, col)),
                                     static_cast<std::size_t>(sqlite3_column_bytes(s, col))});
      return;
    default:
      throw DbError("sync", std::string("column ") + sqlite3_column_name(s, col) +
                                " holds a blob, which the central store does not keep");
  }
}

// A table's rows for one run: every value as COPY text, tagged with its kind so the digest
// tells 1 from 1.0 from '1' and NULL from the text "\N".
struct Rows {
  std::vector<std::string> columns;
  std::vector<std::vector<std::string>> cells;  // tag + COPY text; "N" for NULL

  int index(const std::string& column) const {
    for (std::size_t i = 0; i < columns.size(); ++i)
      if (columns[i] == column) return static_cast<int>(i);
    return -1;
  }
};

Rows read_rows(Local& local, const char* sql, int64_t run, const char* drop) {
  sqlite3_stmt* s = local.query(sql, run);
  Rows rows;
  std::vector<int> keep;
  const int n = sqlite3_column_count(s);
  for (int c = 0; c < n; ++c) {
    const std::string name = sqlite3_column_name(s, c);
    if (drop && name == drop) continue;
    keep.push_back(c);
    rows.columns.push_back(name);
  }
  while (local.step(s)) {
    std::vector<std::string> row;
    row.reserve(keep.size());
    for (int c : keep) {
      const int type = sqlite3_column_type(s, c);
      std::string cell(1, type == SQLITE_NULL      ? 'N'
                          : type == SQLITE_INTEGER ? 'I'
                          : type == SQLITE_FLOAT   ? 'R'
                                                   : 'T');
      if (type != SQLITE_NULL) append_value(cell, s, c);
      row.push_back(std::move(cell));
    }
    rows.cells.push_back(std::move(row));
  }
  return rows;
}

// --- Digests ---

std::string sha256_hex(const std::string& data) {
  unsigned char md[EVP_MAX_MD_SIZE];
  unsigned int len = 0;
  if (EVP_Digest(data.data(), data.size(), md, &len, EVP_sha256(), nullptr) != 1)
    throw DbError("sync", "SHA-256 failed");
  static const char* hex = "0123456789abcdef";
  std::string out;
  for (unsigned int i = 0; i < len; ++i) {
    out += hex[md[i] >> 4];
    out += hex[md[i] & 15];
  }
  return out;
}

struct Digest {
  std::string columns;  // comma-separated
  int64_t rows = 0;
  std::string sha256;
  bool operator==(const Digest&) const = default;
};

std::string join(const std::vector<std::string>& v) {
  std::string out;
  for (const auto& s : v) out += (out.empty() ? "" : ",") + s;
  return out;
}

std::vector<std::string> split(const std::string& s) {
  std::vector<std::string> out;
  std::size_t from = 0;
  while (from <= s.size() && !s.empty()) {
    std::size_t comma = s.find(',', from);
    if (comma == std::string::npos) comma = s.size();
    out.push_back(s.substr(from, comma - from));
    from = comma + 1;
  }
  return out;
}

// The digest of the first `n` rows over `columns` (a digest made by an earlier sync names its
// columns; a column since added is not part of it). nullopt when a column is gone.
std::optional<Digest> digest(const Rows& rows, const std::vector<std::string>& columns,
                             std::size_t n) {
  std::vector<int> idx;
  for (const auto& c : columns) {
    const int i = rows.index(c);
    if (i < 0) return std::nullopt;
    idx.push_back(i);
  }
  std::string data;
  for (std::size_t r = 0; r < n && r < rows.cells.size(); ++r) {
    for (int i : idx) (data += rows.cells[r][static_cast<std::size_t>(i)]) += '\t';
    data += '\n';
  }
  return Digest{join(columns), static_cast<int64_t>(std::min(n, rows.cells.size())),
                sha256_hex(data)};
}

// One run as the bench holds it, without its samples.
struct LocalRun {
  int64_t id = 0;
  Rows run;  // one row
  Rows identity;
  std::map<std::string, Rows> tables;

  std::string cell(const char* column) const {
    const int i = run.index(column);
    return i < 0 ? std::string() : run.cells[0][static_cast<std::size_t>(i)].substr(1);
  }
};

LocalRun read_local(Local& local, int64_t id) {
  LocalRun r;
  r.id = id;
  r.run = read_rows(local, "SELECT * FROM runs WHERE id = ?1", id, nullptr);
  for (const char* c : kIdentity) {
    const int i = r.run.index(c);
    r.identity.columns.emplace_back(c);
    if (r.identity.cells.empty()) r.identity.cells.emplace_back();
    r.identity.cells[0].push_back(i < 0 ? "N" : r.run.cells[0][static_cast<std::size_t>(i)]);
  }
  for (const Table& t : kTables) r.tables[t.name] = read_rows(local, t.select, id, t.drop);
  return r;
}

// Every digest the central copy will carry, keyed by table.
std::map<std::string, Digest> digests_of(const LocalRun& r) {
  std::map<std::string, Digest> out;
  out["runs"] = *digest(r.run, r.run.columns, 1);
  out["identity"] = *digest(r.identity, r.identity.columns, 1);
  for (const auto& [name, rows] : r.tables)
    out[name] = *digest(rows, rows.columns, rows.cells.size());
  return out;
}

// --- The central copy ---

struct CentralRun {
  int64_t id = 0;
  std::string status;
  std::string station;
  std::map<std::string, Digest> digests;
};

// Runs with any of these UUIDs, with their digests.
std::map<std::string, CentralRun> fetch_central(Conn& c, const std::vector<std::string>& uuids,
                                                bool for_update) {
  std::map<std::string, CentralRun> out;
  if (uuids.empty()) return out;
  std::string array = "{";
  for (const auto& u : uuids) {
    array += array.size() > 1 ? ",\"" : "\"";
    for (char ch : u) {
      if (ch == '"' || ch == '\\') array += '\\';
      array += ch;
    }
    array += '"';
  }
  array += "}";
  // FOR UPDATE of the runs rows only: a second sync of the same run waits for the first.
  const std::string sql = std::string(
                              "SELECT r.uuid, r.id, r.status, r.station, d.tbl, d.columns, "
                              "d.rows, d.sha256 FROM runs r LEFT JOIN run_digests d ON "
                              "d.run_id = r.id WHERE r.uuid = ANY($1::text[])") +
                          (for_update ? " FOR UPDATE OF r" : "");
  const Result r = c.exec("sync", sql, Params().add(array));
  for (int i = 0; i < r.rows(); ++i) {
    CentralRun& run = out[std::string(r.text(i, 0))];
    run.id = r.integer(i, 1);
    run.status = r.text(i, 2);
    run.station = r.text(i, 3);
    if (!r.null(i, 4))
      run.digests[std::string(r.text(i, 4))] =
          Digest{std::string(r.text(i, 5)), r.integer(i, 6), std::string(r.text(i, 7))};
  }
  return out;
}

enum class Verdict { present, replace, refuse };

struct Decision {
  Verdict verdict = Verdict::refuse;
  std::string why;
};

// Compares the bench's run with its central copy (docs/fleet.md, "Conflicts").
Decision decide(const LocalRun& local, const CentralRun& central) {
  auto same = [&](const Rows& rows, const std::string& name, bool prefix, int64_t* more) {
    const auto it = central.digests.find(name);
    // A table the central copy has no digest of (added since) held nothing then.
    const Digest theirs =
        it != central.digests.end() ? it->second : Digest{join(rows.columns), 0, {}};
    const auto n = static_cast<std::size_t>(theirs.rows);
    if (!prefix && rows.cells.size() != n) return false;
    if (rows.cells.size() < n) return false;
    if (more) *more += static_cast<int64_t>(rows.cells.size() - n);
    if (n == 0) return true;
    const auto mine = digest(rows, split(theirs.columns), n);
    return mine && mine->sha256 == theirs.sha256;
  };
  const std::string another =
      "the central store holds a different run with this UUID (from station " + central.station +
      ")";
  if (!same(local.identity, "identity", false, nullptr))
    return {Verdict::refuse, another + ": it names another start, recipe or sensor"};
  int64_t more = 0;
  std::string differs = same(local.run, "runs", false, nullptr) ? "" : "the run's row differs";
  for (const Table& t : kTables)
    if (!same(local.tables.at(t.name), t.name, t.part == Part::annotation, &more) &&
        differs.empty())
      differs = std::string("its ") + t.name + " differ";
  if (differs.empty()) return {more == 0 ? Verdict::present : Verdict::replace, ""};
  // An interrupted run may since have been resumed on its bench: the one rewrite of a run's
  // record there is, and only of the same run (same identity).
  if (central.status == "interrupted") return {Verdict::replace, ""};
  return {Verdict::refuse, another + ": " + differs};
}

// --- Writing ---

std::string quoted(const std::string& column) {
  std::string out = "\"";
  for (char ch : column) {
    const bool plain = (ch >= 'a' && ch <= 'z') || (ch >= 'A' && ch <= 'Z') ||
                       (ch >= '0' && ch <= '9') || ch == '_';
    if (!plain) throw DbError("sync", "column name '" + column + "' is not a plain name");
    // Unquoted names fold to lower case in PostgreSQL; quoted ones must be given so.
    out += static_cast<char>(ch >= 'A' && ch <= 'Z' ? ch - 'A' + 'a' : ch);
  }
  return out + "\"";
}

std::optional<std::string> param_of(const std::string& cell) {
  if (cell[0] == 'N') return std::nullopt;
  // Parameters are raw text, not COPY text: undo the escaping of text values.
  if (cell[0] != 'T') return cell.substr(1);
  std::string out;
  for (std::size_t i = 1; i < cell.size(); ++i) {
    if (cell[i] == '\\' && i + 1 < cell.size()) {
      const char e = cell[++i];
      out += e == 't' ? '\t' : e == 'n' ? '\n' : e == 'r' ? '\r' : e;
    } else {
      out += cell[i];
    }
  }
  return out;
}

std::string month_of(const LocalRun& r) {
  const std::string started = r.cell("started_at");
  if (started.size() < 7 || started[4] != '-')
    throw DbError("sync", "run " + std::to_string(r.id) + ": its start '" + started +
                              "' is not an ISO 8601 time");
  return started.substr(0, 7) + "-01";
}

// The runs row: inserted (returning the new central id) or, for a replacement, updated in
// place so the central id, which reports and links name, stays the same.
int64_t write_run_row(Conn& c, const LocalRun& r, const std::string& station,
                      const std::string& month, std::optional<int64_t> existing) {
  Params p;
  std::vector<std::string> names;
  for (std::size_t i = 0; i < r.run.columns.size(); ++i) {
    const std::string& col = r.run.columns[i];
    names.push_back(quoted(col == "id" ? "local_id" : col));
    p.add(param_of(r.run.cells[0][i]));
  }
  std::string sql;
  if (existing) {
    sql = "UPDATE runs SET ";
    for (std::size_t i = 0; i < names.size(); ++i)
      sql += (i ? ", " : "") + names[i] + " = $" + std::to_string(i + 1);
    sql += ", synced_at = now() WHERE id = $" + std::to_string(names.size() + 1);
    p.add(*existing);
    c.exec("sync", sql, p);
    return *existing;
  }
  sql = "INSERT INTO runs (station, month";
  std::string values = "$1, $2";
  for (std::size_t i = 0; i < names.size(); ++i) {
    sql += ", " + names[i];
    values += ", $" + std::to_string(i + 3);
  }
  sql += ") VALUES (" + values + ") RETURNING id";
  Params all;
  all.add(station).add(month);
  for (const auto& v : p.values()) all.add(v);
  return c.exec("sync", sql, all).integer(0, 0);
}

void copy_rows(Conn& c, const char* table, const Rows& rows, int64_t central_id) {
  if (rows.cells.empty()) return;
  const int run_col = rows.index("run_id");
  std::string cols;
  for (const auto& col : rows.columns) cols += (cols.empty() ? "" : ", ") + quoted(col);
  c.copy_begin("sync", std::string("COPY ") + table + " (" + cols + ") FROM STDIN");
  std::string data;
  const std::string id = std::to_string(central_id);
  for (const auto& row : rows.cells) {
    for (std::size_t i = 0; i < row.size(); ++i) {
      if (i) data += '\t';
      if (static_cast<int>(i) == run_col)
        data += id;
      else if (row[i][0] == 'N')
        data += "\\N";
      else
        data.append(row[i], 1);
    }
    data += '\n';
  }
  c.copy_put("sync", data);
  c.copy_end("sync");
}

// Streams the run's samples from SQLite into one COPY; returns how many.
int64_t copy_samples(Conn& c, Local& local, int64_t local_id, int64_t central_id,
                     const std::string& month) {
  sqlite3_stmt* s = local.query(kSamplesSelect, local_id);
  const std::string prefix = std::to_string(central_id) + '\t' + month + '\t';
  // Sent in pieces of 64 kB: the server parses each while the next is formatted. A run's
  // samples (about 1 MB for a paper run) as one piece would leave it idle until the end.
  constexpr std::size_t kChunk = 1 << 16;
  std::string data;
  data.reserve(kChunk + 4096);
  int64_t n = 0;
  bool started = false;
  const int cols = sqlite3_column_count(s);
  while (local.step(s)) {
    if (!started) {
      c.copy_begin("sync", kSamplesCopy);
      started = true;
    }
    data += prefix;
    for (int i = 0; i < cols; ++i) {
      if (i) data += '\t';
      if (sqlite3_column_type(s, i) == SQLITE_NULL)
        data += "\\N";
      else
        append_value(data, s, i);
    }
    data += '\n';
    ++n;
    if (data.size() >= kChunk) {
      c.copy_put("sync", data);
      data.clear();
    }
  }
  if (started) {
    c.copy_put("sync", data);
    c.copy_end("sync");
  }
  return n;
}

void write_digests(Conn& c, int64_t central_id, const std::map<std::string, Digest>& digests) {
  c.copy_begin("sync", "COPY run_digests (run_id, tbl, columns, rows, sha256) FROM STDIN");
  std::string data;
  for (const auto& [tbl, d] : digests) {
    data += std::to_string(central_id) + '\t' + tbl + '\t';
    detail::append_copy_text(data, d.columns);
    data += '\t' + std::to_string(d.rows) + '\t' + d.sha256 + '\n';
  }
  c.copy_put("sync", data);
  c.copy_end("sync");
}

void delete_children(Conn& c, int64_t central_id, const std::string& month) {
  const Params id = Params().add(central_id);
  c.exec("sync", "DELETE FROM samples WHERE run_id = $1 AND month = $2",
         Params().add(central_id).add(month));
  for (auto t = kTables.rbegin(); t != kTables.rend(); ++t)
    c.exec("sync", std::string("DELETE FROM ") + t->name + " WHERE run_id = $1", id);
  c.exec("sync", "DELETE FROM run_digests WHERE run_id = $1", id);
}

// A certificate number the central store already gives to another run: that run's
// description, for the refusal. Numbers are made on each bench from its station id, so two
// benches sharing an id (or both naming none) can give one number twice; the central store
// keeps the first and refuses the second rather than let one number name two calibrations.
std::optional<std::string> certificate_taken(Conn& c, const LocalRun& r) {
  const Rows& certs = r.tables.at("certificates");
  const int col = certs.index("number");
  if (certs.cells.empty() || col < 0) return std::nullopt;
  for (const auto& row : certs.cells) {
    const auto number = param_of(row[static_cast<std::size_t>(col)]);
    if (!number) continue;
    const Result taken = c.exec("sync",
                                "SELECT r.id, r.station, r.local_id FROM certificates k "
                                "JOIN runs r ON r.id = k.run_id WHERE k.number = $1 "
                                "AND r.uuid <> $2",
                                Params().add(*number).add(r.cell("uuid")));
    if (taken.rows() > 0)
      return "the central store holds certificate " + *number + " for another run (central run " +
             std::string(taken.text(0, 0)) + ": run " + std::string(taken.text(0, 2)) +
             " of station " + std::string(taken.text(0, 1)) + ")";
  }
  return std::nullopt;
}

struct Outcome {
  Verdict verdict;
  std::string why;
  int64_t samples = 0;
};

// One run in one transaction: decided again under the run row's lock (another sync may have
// stored it since the batch look-up), then written whole or not at all.
Outcome sync_run(CentralStore::Impl& impl, Local& local, const LocalRun& r,
                 const std::string& station) {
  Conn& c = *impl.conn;
  const std::string uuid = r.cell("uuid");
  const std::string month = month_of(r);
  detail::ensure_partition(impl, month);
  for (int attempt = 0;; ++attempt) {
    try {
      Tx tx(c, "sync");
      const auto found = fetch_central(c, {uuid}, true);
      std::optional<int64_t> existing;
      if (const auto it = found.find(uuid); it != found.end()) {
        const Decision d = decide(r, it->second);
        if (d.verdict != Verdict::replace) return {d.verdict, d.why, 0};
        existing = it->second.id;
      }
      if (const auto why = certificate_taken(c, r)) return {Verdict::refuse, *why, 0};
      if (existing) delete_children(c, *existing, month);
      const int64_t id = write_run_row(c, r, station, month, existing);
      for (const Table& t : kTables) copy_rows(c, t.name, r.tables.at(t.name), id);
      const int64_t n = copy_samples(c, local, r.id, id, month);
      write_digests(c, id, digests_of(r));
      tx.commit();
      return {Verdict::replace, "", n};
    } catch (const detail::PgError& e) {
      // Another sync inserted the same UUID, or another run with the same certificate
      // number, between our look-up and our insert: look again, which then tells which.
      if (e.sqlstate() != detail::kUniqueViolation || attempt > 0) throw;
    }
  }
}

}  // namespace

SyncResult sync_database(const std::string& sqlite_path, CentralStore& central,
                         const SyncOptions& options) {
  CentralStore::Impl& impl = central.impl();
  Conn& c = *impl.conn;
  if (options.station.empty()) throw DbError("sync", "no station id");
  // Known before its first run is written (runs reference it); a sync that stores nothing
  // changes nothing, not even a time.
  c.exec("sync", "INSERT INTO stations (id) VALUES ($1) ON CONFLICT (id) DO NOTHING",
         Params().add(options.station));

  Local local(sqlite_path);
  std::vector<std::pair<int64_t, std::string>> finished;
  {
    sqlite3_stmt* s =
        local.query("SELECT id, uuid FROM runs WHERE status <> 'running' ORDER BY id", 0);
    while (local.step(s))
      finished.emplace_back(sqlite3_column_int64(s, 0),
                            reinterpret_cast<const char*>(sqlite3_column_text(s, 1)));
  }

  SyncResult result;
  constexpr std::size_t kBatch = 1000;
  for (std::size_t from = 0; from < finished.size(); from += kBatch) {
    std::vector<std::string> uuids;
    for (std::size_t i = from; i < std::min(finished.size(), from + kBatch); ++i)
      uuids.push_back(finished[i].second);
    const auto known = fetch_central(c, uuids, false);
    for (std::size_t i = from; i < std::min(finished.size(), from + kBatch); ++i) {
      const auto& [id, uuid] = finished[i];
      const LocalRun r = read_local(local, id);
      if (const auto it = known.find(uuid); it != known.end()) {
        const Decision d = decide(r, it->second);
        if (d.verdict == Verdict::present) {
          ++result.present;
          continue;
        }
        if (d.verdict == Verdict::refuse) {
          result.refused.push_back({id, uuid, d.why});
          continue;
        }
      }
      const Outcome o = sync_run(impl, local, r, options.station);
      if (o.verdict == Verdict::present) {
        ++result.present;
      } else if (o.verdict == Verdict::refuse) {
        result.refused.push_back({id, uuid, o.why});
      } else {
        ++result.runs;
        result.samples += o.samples;
        result.stored.push_back(id);
        if (options.committed) options.committed(id);
      }
    }
  }
  if (result.runs > 0)
    c.exec("sync", "UPDATE stations SET last_sync = now() WHERE id = $1",
           Params().add(options.station));
  return result;
}

}  // namespace hb::db::pg
