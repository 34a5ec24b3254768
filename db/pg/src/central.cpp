// Opening the central store, and reading runs back from it as the SQLite store reads them.
#include <algorithm>
#include <bit>
#include <cmath>
#include <cstdio>
#include <cstdlib>

#include "central_impl.hpp"

namespace hb::db::pg {

using detail::Conn;
using detail::Params;
using detail::Result;

namespace {

bool starts_with(const std::string& s, const char* p) { return s.rfind(p, 0) == 0; }

// A percent-decoded copy, for the password as it might also appear in a message.
std::string percent_decoded(const std::string& s) {
  std::string out;
  for (std::size_t i = 0; i < s.size(); ++i) {
    if (s[i] == '%' && i + 2 < s.size()) {
      out += static_cast<char>(std::strtol(s.substr(i + 1, 2).c_str(), nullptr, 16));
      i += 2;
    } else {
      out += s[i];
    }
  }
  return out;
}

struct InspectedUri {
  std::string display;
  std::vector<std::string> secrets;
};

// Splits the password off the URI's user information and its query, without trusting the URI
// to be well formed: this also redacts the names that are then refused.
InspectedUri inspect(const std::string& uri) {
  InspectedUri out;
  const auto scheme = uri.find("://");
  if (scheme == std::string::npos) {
    out.display = uri;
    return out;
  }
  const std::size_t start = scheme + 3;
  std::size_t auth_end = uri.find_first_of("/?", start);
  if (auth_end == std::string::npos) auth_end = uri.size();
  std::string authority = uri.substr(start, auth_end - start);
  if (const auto at = authority.rfind('@'); at != std::string::npos) {
    std::string userinfo = authority.substr(0, at);
    if (const auto colon = userinfo.find(':'); colon != std::string::npos) {
      const std::string pw = userinfo.substr(colon + 1);
      out.secrets.push_back(pw);
      out.secrets.push_back(percent_decoded(pw));
      userinfo.resize(colon);
    }
    authority = userinfo + "@" + authority.substr(at + 1);
  }
  std::string rest = uri.substr(auth_end);
  if (const auto q = rest.find('?'); q != std::string::npos) {
    std::string kept;
    std::string query = rest.substr(q + 1);
    std::size_t from = 0;
    while (from <= query.size()) {
      std::size_t amp = query.find('&', from);
      if (amp == std::string::npos) amp = query.size();
      const std::string param = query.substr(from, amp - from);
      if (starts_with(param, "password=")) {
        out.secrets.push_back(param.substr(9));
        out.secrets.push_back(percent_decoded(param.substr(9)));
      } else if (!param.empty()) {
        kept += (kept.empty() ? "" : "&") + param;
      }
      from = amp + 1;
    }
    rest = rest.substr(0, q) + (kept.empty() ? "" : "?" + kept);
  }
  out.display = uri.substr(0, start) + authority + rest;
  // Longest first, so a password that contains another one's text is scrubbed whole.
  std::sort(out.secrets.begin(), out.secrets.end(),
            [](const std::string& a, const std::string& b) { return a.size() > b.size(); });
  return out;
}

InspectedUri checked(const std::string& uri) {
  InspectedUri in = inspect(uri);
  if (!is_central_uri(uri)) throw UriError("open", in.display + ": not a postgresql:// URI");
  char* err = nullptr;
  PQconninfoOption* opts = PQconninfoParse(uri.c_str(), &err);
  if (opts == nullptr) {
    std::string why = err ? err : "cannot parse it";
    PQfreemem(err);
    for (const auto& s : in.secrets)
      for (auto p = why.find(s); !s.empty() && p != std::string::npos; p = why.find(s))
        why.replace(p, s.size(), "***");
    while (!why.empty() && why.back() == '\n') why.pop_back();
    throw UriError("open", in.display + ": not a valid PostgreSQL URI: " + why);
  }
  // What libpq would only find wrong when it connects, refused here as the bad input it is.
  std::string bad;
  for (PQconninfoOption* o = opts; o->keyword; ++o) {
    const std::string key = o->keyword;
    if (!o->val) continue;
    const std::string val = o->val;
    if (key == "password" && !val.empty()) in.secrets.push_back(val);
    if (key == "port") {
      std::size_t from = 0;
      while (bad.empty() && from <= val.size()) {
        std::size_t comma = val.find(',', from);
        if (comma == std::string::npos) comma = val.size();
        const std::string port = val.substr(from, comma - from);
        if (!port.empty() && (port.find_first_not_of("0123456789") != std::string::npos ||
                              port.size() > 5 || std::stoi(port) > 65535))
          bad = "port '" + port + "' is not a port number";
        from = comma + 1;
      }
    }
    if (key == "sslmode" && !val.empty() && val != "disable" && val != "allow" && val != "prefer" &&
        val != "require" && val != "verify-ca" && val != "verify-full")
      bad = "sslmode '" + val +
            "' is not one of disable, allow, prefer, require, verify-ca, verify-full";
  }
  PQconninfoFree(opts);
  if (!bad.empty()) throw UriError("open", in.display + ": not a valid PostgreSQL URI: " + bad);
  return in;
}

// The columns every run query reads, in the order read_run takes them.
constexpr const char* kRunColumns =
    "id, uuid, recipe_name, recipe_text, recipe_sha256, config_json, coil_model, coil_serial, "
    "coil_firmware, mag_model, mag_serial, mag_firmware, dut_serial, operator, software_version, "
    "seed, started_at, ended_at, status, reason, owner_pid, lease_until, purpose, customer, "
    "station";
#define HB_PG_STEP_COLUMNS                                                                   \
  "run_id, idx, kind, role, label, source, field_x_nT, field_y_nT, field_z_nT, "             \
  "settle_s, samples_planned, tolerance_nT, session, limit_per_axis_nT, "                    \
  "readback_start_x_nT, readback_start_y_nT, readback_start_z_nT, readback_end_x_nT, "       \
  "readback_end_y_nT, readback_end_z_nT, status, started_at, ended_at, n_valid, n_invalid, " \
  "power_session"
#define HB_PG_FIT_COLUMNS                                                                \
  "id, run_id, model, created_at, software_version, parameters_json, B0_x_nT, B0_y_nT, " \
  "B0_z_nT, b_x_nT, b_y_nT, b_z_nT, cond_A"
#define HB_PG_VALIDATION_COLUMNS                                                          \
  "id, fit_id, run_id, model, created_at, limit_per_axis_nT, passed, max_axis_error_nT, " \
  "mean_modulus_nT, max_modulus_nT, vectors_json, decision_rule, decision"

// Reads the columns of one row in order.
class Cols {
 public:
  Cols(const Result& r, int row) : r_(r), row_(row) {}
  std::string text() { return std::string(r_.text(row_, col_++)); }
  std::optional<std::string> opt_text() {
    if (r_.null(row_, col_)) return ++col_, std::nullopt;
    return text();
  }
  int64_t integer() { return r_.integer(row_, col_++); }
  std::optional<int64_t> opt_integer() {
    if (r_.null(row_, col_)) return ++col_, std::nullopt;
    return integer();
  }
  double real() { return r_.real(row_, col_++); }
  std::optional<double> opt_real() {
    if (r_.null(row_, col_)) return ++col_, std::nullopt;
    return real();
  }
  bool boolean() { return r_.text(row_, col_++) == "t"; }
  std::optional<bool> opt_boolean() {
    if (r_.null(row_, col_)) return ++col_, std::nullopt;
    return boolean();
  }
  Vec3 vec3() { return {real(), real(), real()}; }
  // As the SQLite store reads a triple: absent when all three are NULL, NaN for one NULL.
  std::optional<Vec3> opt_vec3() {
    std::array<std::optional<double>, 3> c{opt_real(), opt_real(), opt_real()};
    if (!c[0] && !c[1] && !c[2]) return std::nullopt;
    const double nan = std::nan("");
    return Vec3{c[0].value_or(nan), c[1].value_or(nan), c[2].value_or(nan)};
  }

 private:
  const Result& r_;
  int row_;
  int col_ = 0;
};

RunRecord read_run(const Result& r, int row) {
  Cols c(r, row);
  RunRecord run;
  run.id = c.integer();
  run.uuid = c.text();
  run.recipe_name = c.text();
  run.recipe_text = c.text();
  run.recipe_sha256 = c.text();
  run.config_json = c.text();
  run.coil_model = c.text();
  run.coil_serial = c.text();
  run.coil_firmware = c.text();
  run.mag_model = c.text();
  run.mag_serial = c.text();
  run.mag_firmware = c.text();
  run.dut_serial = c.text();
  run.operator_name = c.text();
  run.software_version = c.text();
  if (auto seed = c.opt_integer()) run.seed = std::bit_cast<uint64_t>(*seed);
  run.started_at = c.text();
  run.ended_at = c.opt_text();
  run.status = run_status_of(c.text());
  run.reason = c.opt_text();
  run.owner_pid = c.opt_integer();
  run.lease_until = c.opt_text();
  run.purpose = c.text();
  run.customer = c.text();
  run.station = c.text();
  return run;
}

StepRecord read_step(const Result& r, int row) {
  Cols c(r, row);
  StepRecord s;
  s.run_id = c.integer();
  s.idx = static_cast<int>(c.integer());
  // The central store does not keep a bench's step row ids; the plan index names a step.
  s.id = s.idx;
  s.kind = c.text();
  s.role = c.text();
  s.label = c.text();
  s.source = c.text();
  s.field_nT = c.vec3();
  s.settle_s = c.real();
  s.samples_planned = c.integer();
  s.tolerance_nT = c.real();
  s.session = c.opt_integer();
  s.limit_per_axis_nT = c.opt_real();
  s.readback_start_nT = c.opt_vec3();
  s.readback_end_nT = c.opt_vec3();
  s.status = step_status_of(c.text());
  s.started_at = c.opt_text();
  s.ended_at = c.opt_text();
  s.n_valid = c.integer();
  s.n_invalid = c.integer();
  s.power_session = c.opt_integer();
  return s;
}

FitRecord read_fit(const Result& r, int row) {
  Cols c(r, row);
  FitRecord f;
  f.id = c.integer();
  f.run_id = c.integer();
  f.model = c.text();
  f.created_at = c.text();
  f.software_version = c.text();
  f.parameters_json = c.text();
  f.B0_nT = c.vec3();
  f.b_nT = c.opt_vec3();
  f.cond_A = c.opt_real();
  return f;
}

ValidationRecord read_validation(const Result& r, int row) {
  Cols c(r, row);
  ValidationRecord v;
  v.id = c.integer();
  v.fit_id = c.integer();
  v.run_id = c.integer();
  v.model = c.text();
  v.created_at = c.text();
  v.limit_per_axis_nT = c.real();
  v.passed = c.boolean();
  v.max_axis_error_nT = c.real();
  v.mean_modulus_nT = c.real();
  v.max_modulus_nT = c.real();
  v.vectors_json = c.text();
  v.decision_rule = c.text();
  v.decision = c.opt_text().value_or(v.passed ? "pass" : "fail");
  return v;
}

}  // namespace

std::string redact_uri(const std::string& uri) { return checked(uri).display; }

CentralStore::CentralStore(std::unique_ptr<Impl> impl) : impl_(std::move(impl)) {}
CentralStore::CentralStore(CentralStore&&) noexcept = default;
CentralStore& CentralStore::operator=(CentralStore&&) noexcept = default;
CentralStore::~CentralStore() = default;

int CentralStore::latest_schema_version() { return detail::latest_version(); }

CentralStore CentralStore::open(const std::string& uri, Access access) {
  InspectedUri in = checked(uri);
  auto impl = std::make_unique<Impl>();
  impl->conn = std::make_unique<Conn>(uri, in.display, in.secrets);
  Conn& c = *impl->conn;
  if (access == Access::write) {
    detail::migrate(c);
  } else {
    const int v = detail::schema_version(c);
    if (v == 0)
      throw MissingStoreError("open", in.display +
                                          ": no bench central store here (no run was ever synced "
                                          "to it: `bench sync --to` creates it)");
    if (v > latest_schema_version())
      throw DbError("open", in.display + ": the central store has schema version " +
                                std::to_string(v) + " but this software knows versions up to " +
                                std::to_string(latest_schema_version()) + "; use a newer bench");
  }
  return CentralStore(std::move(impl));
}

const std::string& CentralStore::display_uri() const { return impl_->conn->display(); }

int CentralStore::schema_version() { return detail::schema_version(*impl_->conn); }

std::optional<RunRecord> CentralStore::run(int64_t id) {
  static const std::string sql = std::string("SELECT ") + kRunColumns + " FROM runs WHERE id = $1";
  const Result r = impl_->conn->prepared("run", "run", sql.c_str(), Params().add(id));
  if (r.rows() == 0) return std::nullopt;
  return read_run(r, 0);
}

std::optional<RunRecord> CentralStore::run_by_uuid(const std::string& uuid) {
  static const std::string sql =
      std::string("SELECT ") + kRunColumns + " FROM runs WHERE uuid = $1";
  const Result r =
      impl_->conn->prepared("run_by_uuid", "run_by_uuid", sql.c_str(), Params().add(uuid));
  if (r.rows() == 0) return std::nullopt;
  return read_run(r, 0);
}

std::vector<RunRecord> CentralStore::runs(const std::optional<std::string>& dut_serial) {
  // Two statements, not one with "$1 IS NULL OR ...": a prepared statement's generic plan for
  // that could not use the serial's index, and the central store holds every bench's runs.
  static const std::string all =
      std::string("SELECT ") + kRunColumns + " FROM runs ORDER BY started_at DESC, id DESC";
  static const std::string one = std::string("SELECT ") + kRunColumns +
                                 " FROM runs WHERE dut_serial = $1 "
                                 "ORDER BY started_at DESC, id DESC";
  const Result r = dut_serial ? impl_->conn->prepared("runs", "runs_of_serial", one.c_str(),
                                                      Params().add(*dut_serial))
                              : impl_->conn->prepared("runs", "runs", all.c_str());
  std::vector<RunRecord> out;
  for (int i = 0; i < r.rows(); ++i) out.push_back(read_run(r, i));
  return out;
}

std::optional<int64_t> CentralStore::latest_completed_run(
    const std::string& dut_serial, const std::optional<std::string>& purpose,
    const std::optional<std::string>& recipe) {
  // The serial's index narrows it to the serial's runs whichever filters are given.
  const Result r = impl_->conn->prepared(
      "latest_completed_run", "latest_completed_run",
      "SELECT id FROM runs WHERE dut_serial = $1 AND status = 'completed' "
      "AND ($2::text IS NULL OR purpose = $2) AND ($3::text IS NULL OR recipe_name = $3) "
      "ORDER BY started_at DESC, id DESC LIMIT 1",
      Params().add(dut_serial).add(purpose).add(recipe));
  if (r.rows() == 0) return std::nullopt;
  return r.integer(0, 0);
}

// As the SQLite store's listing: the first model fitted is the recipe's own, and the verdict
// is its latest validation.
#define HB_PG_SUMMARY_SELECT                                                              \
  "SELECT r.id, r.uuid, r.dut_serial, r.recipe_name, r.purpose, r.status, r.started_at, " \
  "r.ended_at, f.model, "                                                                 \
  "(SELECT v.decision FROM validations v WHERE v.run_id = r.id AND v.model = f.model "    \
  " ORDER BY v.id DESC LIMIT 1), "                                                        \
  "(SELECT c.number FROM certificates c WHERE c.run_id = r.id) "                          \
  "FROM runs r LEFT JOIN fits f ON f.run_id = r.id "                                      \
  "AND f.id = (SELECT min(id) FROM fits WHERE run_id = r.id) "

std::vector<RunSummary> CentralStore::run_summaries(const std::optional<std::string>& dut_serial,
                                                    std::size_t limit) {
  // Two statements, as for runs(): the serial's index gives its runs in order.
  const auto n = static_cast<int64_t>(limit);
  const Result r = dut_serial ? impl_->conn->prepared("run_summaries", "run_summaries_of_serial",
                                                      HB_PG_SUMMARY_SELECT
                                                      "WHERE r.dut_serial = $1 "
                                                      "ORDER BY r.started_at DESC, r.id DESC "
                                                      "LIMIT $2",
                                                      Params().add(*dut_serial).add(n))
                              : impl_->conn->prepared("run_summaries", "run_summaries",
                                                      HB_PG_SUMMARY_SELECT
                                                      "ORDER BY r.started_at DESC, r.id DESC "
                                                      "LIMIT $1",
                                                      Params().add(n));
  std::vector<RunSummary> out;
  for (int i = 0; i < r.rows(); ++i) {
    Cols c(r, i);
    RunSummary s;
    s.id = c.integer();
    s.uuid = c.text();
    s.dut_serial = c.text();
    s.recipe_name = c.text();
    s.purpose = c.text();
    s.status = run_status_of(c.text());
    s.started_at = c.text();
    s.ended_at = c.opt_text();
    s.model = c.opt_text();
    s.decision = c.opt_text();
    if (s.decision) s.passed = *s.decision == "pass";
    s.certificate = c.opt_text();
    out.push_back(std::move(s));
  }
  return out;
}

int64_t CentralStore::count_runs(const std::optional<std::string>& dut_serial) {
  const Result r =
      dut_serial ? impl_->conn->prepared("count_runs", "count_runs_of_serial",
                                         "SELECT count(*) FROM runs WHERE dut_serial = $1",
                                         Params().add(*dut_serial))
                 : impl_->conn->prepared("count_runs", "count_runs", "SELECT count(*) FROM runs");
  return r.integer(0, 0);
}

std::vector<HistoryRecord> CentralStore::history(const std::string& dut_serial,
                                                 const std::string& model, std::size_t limit) {
  // Every bench's calibrations of the serial together, each naming the bench it came from.
  const Result r = impl_->conn->prepared(
      "history", "history",
      "SELECT r.id, r.started_at, r.station, r.ended_at, f.parameters_json, "
      "(SELECT v.decision FROM validations v WHERE v.run_id = r.id AND v.fit_id = f.id "
      " ORDER BY v.id DESC LIMIT 1), "
      "c.number "
      "FROM runs r "
      "JOIN fits f ON f.run_id = r.id AND f.id = (SELECT max(id) FROM fits "
      "                                           WHERE run_id = r.id AND model = $2) "
      "LEFT JOIN certificates c ON c.run_id = r.id "
      "WHERE r.dut_serial = $1 AND r.purpose = 'calibration' AND r.status = 'completed' "
      "ORDER BY r.started_at DESC, r.id DESC LIMIT $3",
      Params().add(dut_serial).add(model).add(static_cast<int64_t>(limit)));
  std::vector<HistoryRecord> out;
  for (int i = 0; i < r.rows(); ++i) {
    Cols c(r, i);
    HistoryRecord h;
    h.run_id = c.integer();
    h.started_at = c.text();
    h.station = c.text();
    h.ended_at = c.opt_text();
    h.parameters_json = c.text();
    h.decision = c.opt_text();
    if (h.decision) h.passed = *h.decision == "pass";
    h.certificate = c.opt_text();
    out.push_back(std::move(h));
  }
  return out;
}

std::optional<CertificateRecord> CentralStore::certificate(int64_t run_id) {
  const Result r = impl_->conn->prepared(
      "certificate", "certificate",
      "SELECT sequence, run_id, number, issued_at FROM certificates WHERE run_id = $1",
      Params().add(run_id));
  if (r.rows() == 0) return std::nullopt;
  Cols c(r, 0);
  CertificateRecord cert;
  cert.sequence = c.integer();
  cert.run_id = c.integer();
  cert.number = c.text();
  cert.issued_at = c.text();
  return cert;
}

std::vector<StepRecord> CentralStore::steps(int64_t run_id) {
  const Result r = impl_->conn->prepared(
      "steps", "steps", "SELECT " HB_PG_STEP_COLUMNS " FROM steps WHERE run_id = $1 ORDER BY idx",
      Params().add(run_id));
  std::vector<StepRecord> out;
  for (int i = 0; i < r.rows(); ++i) out.push_back(read_step(r, i));
  return out;
}

std::vector<SampleRecord> CentralStore::samples(int64_t run_id, int idx) {
  // The run's month names the one partition to read.
  const Result r = impl_->conn->prepared(
      "samples", "samples",
      "SELECT seq, t_s, x_nT, y_nT, z_nT, raw_x, raw_y, raw_z, valid FROM samples "
      "WHERE run_id = $1 AND step_idx = $2 "
      "AND month = (SELECT month FROM runs WHERE id = $1) ORDER BY seq",
      Params().add(run_id).add(static_cast<int64_t>(idx)));
  std::vector<SampleRecord> out;
  out.reserve(static_cast<std::size_t>(r.rows()));
  for (int i = 0; i < r.rows(); ++i) {
    Cols c(r, i);
    SampleRecord s;
    s.seq = c.integer();
    s.t_s = c.real();
    s.field_nT = c.vec3();
    for (int32_t& v : s.raw) v = static_cast<int32_t>(c.integer());
    s.valid = c.boolean();
    out.push_back(s);
  }
  return out;
}

int64_t CentralStore::count_samples(int64_t run_id, bool valid_only) {
  const Result r = impl_->conn->prepared(
      "count_samples", "count_samples",
      "SELECT count(*) FROM samples WHERE run_id = $1 "
      "AND month = (SELECT month FROM runs WHERE id = $1) AND (NOT $2::boolean OR valid)",
      Params().add(run_id).add(valid_only ? "true" : "false"));
  return r.integer(0, 0);
}

std::vector<EventRecord> CentralStore::events(int64_t run_id) {
  const Result r = impl_->conn->prepared(
      "events", "events",
      "SELECT id, run_id, at, kind, message, value FROM events WHERE run_id = $1 ORDER BY id",
      Params().add(run_id));
  std::vector<EventRecord> out;
  for (int i = 0; i < r.rows(); ++i) {
    Cols c(r, i);
    EventRecord e;
    e.id = c.integer();
    e.run_id = c.integer();
    e.at = c.text();
    e.kind = event_kind_of(c.text());
    e.message = c.text();
    e.value = c.opt_real();
    out.push_back(std::move(e));
  }
  return out;
}

std::optional<FitRecord> CentralStore::latest_fit(int64_t run_id, const std::string& model) {
  const Result r =
      impl_->conn->prepared("latest_fit", "latest_fit",
                            "SELECT " HB_PG_FIT_COLUMNS
                            " FROM fits WHERE run_id = $1 AND model = $2 ORDER BY id DESC LIMIT 1",
                            Params().add(run_id).add(model));
  if (r.rows() == 0) return std::nullopt;
  return read_fit(r, 0);
}

std::vector<FitRecord> CentralStore::fits(int64_t run_id) {
  const Result r = impl_->conn->prepared(
      "fits", "fits", "SELECT " HB_PG_FIT_COLUMNS " FROM fits WHERE run_id = $1 ORDER BY id",
      Params().add(run_id));
  std::vector<FitRecord> out;
  for (int i = 0; i < r.rows(); ++i) out.push_back(read_fit(r, i));
  return out;
}

std::optional<ValidationRecord> CentralStore::latest_validation(int64_t run_id,
                                                                const std::string& model) {
  const Result r = impl_->conn->prepared(
      "latest_validation", "latest_validation",
      "SELECT " HB_PG_VALIDATION_COLUMNS
      " FROM validations WHERE run_id = $1 AND model = $2 ORDER BY id DESC LIMIT 1",
      Params().add(run_id).add(model));
  if (r.rows() == 0) return std::nullopt;
  return read_validation(r, 0);
}

std::vector<ValidationRecord> CentralStore::validations(int64_t run_id) {
  const Result r = impl_->conn->prepared("validations", "validations",
                                         "SELECT " HB_PG_VALIDATION_COLUMNS
                                         " FROM validations WHERE run_id = $1 ORDER BY id",
                                         Params().add(run_id));
  std::vector<ValidationRecord> out;
  for (int i = 0; i < r.rows(); ++i) out.push_back(read_validation(r, i));
  return out;
}

std::vector<CertificateLogRecord> CentralStore::certificate_log(int64_t run_id) {
  const Result r =
      impl_->conn->prepared("certificate_log", "certificate_log",
                            "SELECT id, run_id, number, action, at, person, fit_id, amends, reason "
                            "FROM certificate_log WHERE run_id = $1 ORDER BY id",
                            Params().add(run_id));
  std::vector<CertificateLogRecord> out;
  for (int i = 0; i < r.rows(); ++i) {
    Cols c(r, i);
    CertificateLogRecord e;
    e.id = c.integer();
    e.run_id = c.integer();
    e.number = c.text();
    e.action = c.text();
    e.at = c.text();
    e.person = c.text();
    e.fit_id = c.opt_integer();
    e.amends = c.opt_text();
    e.reason = c.text();
    out.push_back(std::move(e));
  }
  return out;
}

}  // namespace hb::db::pg
