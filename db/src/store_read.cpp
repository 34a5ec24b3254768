// Reading runs, steps, samples, events, fits and validations back.
#include <algorithm>

#include "schema.hpp"
#include "store_impl.hpp"

namespace hb::db {

int Store::schema_version() { return detail::file_version(impl_->db, "schema_version"); }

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
  Use q(dut_serial ? impl_->stmt(op, "SELECT " HB_RUN_COLUMNS " FROM runs WHERE dut_serial = ?1"
                                     " ORDER BY started_at DESC, id DESC")
                   : impl_->stmt(op, "SELECT " HB_RUN_COLUMNS " FROM runs WHERE ?1 IS NULL"
                                     " ORDER BY started_at DESC, id DESC"),
        op);
  q->bind(dut_serial);
  std::vector<RunRecord> out;
  while (q->step()) out.push_back(read_run(*q));
  return out;
}

std::optional<int64_t> Store::latest_completed_run(const std::string& dut_serial,
                                                   const std::optional<std::string>& purpose,
                                                   const std::optional<std::string>& recipe) {
  constexpr const char* op = "latest_completed_run";
  Use q(impl_->stmt(op,
                    "SELECT id FROM runs WHERE dut_serial = ?1 AND status = 'completed' "
                    "AND (?2 IS NULL OR purpose = ?2) AND (?3 IS NULL OR recipe_name = ?3) "
                    "ORDER BY started_at DESC, id DESC LIMIT 1"),
        op);
  q->bind(dut_serial).bind(purpose).bind(recipe);
  if (!q->step()) return std::nullopt;
  return Row(*q).integer();
}

// The first model fitted is the recipe's own: the listing's verdict is its latest validation.
// Two statements, with and without the serial, so the serial's index also gives the order:
// "?1 IS NULL OR dut_serial = ?1" would scan and sort every run.
#define HB_SUMMARY_SELECT                                                                 \
  "SELECT r.id, r.uuid, r.dut_serial, r.recipe_name, r.purpose, r.status, r.started_at, " \
  "r.ended_at, f.model, "                                                                 \
  "(SELECT v.decision FROM validations v WHERE v.run_id = r.id AND v.model = f.model "    \
  " ORDER BY v.id DESC LIMIT 1), "                                                        \
  "(SELECT c.number FROM certificates c WHERE c.run_id = r.id) "                          \
  "FROM runs r LEFT JOIN fits f ON f.id = (SELECT min(id) FROM fits WHERE run_id = r.id) "

std::vector<RunSummary> Store::run_summaries(const std::optional<std::string>& dut_serial,
                                             std::size_t limit) {
  constexpr const char* op = "run_summaries";
  Use q(dut_serial ? impl_->stmt(op, HB_SUMMARY_SELECT
                                 "WHERE r.dut_serial = ?1 ORDER BY r.started_at DESC, r.id DESC "
                                 "LIMIT ?2")
                   : impl_->stmt(op, HB_SUMMARY_SELECT
                                 "WHERE ?1 IS NULL ORDER BY r.started_at DESC, r.id DESC LIMIT ?2"),
        op);
  q->bind(dut_serial).bind(static_cast<int64_t>(limit));
  std::vector<RunSummary> out;
  while (q->step()) {
    Row r(*q);
    RunSummary s;
    s.id = r.integer();
    s.uuid = r.text();
    s.dut_serial = r.text();
    s.recipe_name = r.text();
    s.purpose = r.text();
    s.status = run_status_of(r.text());
    s.started_at = r.text();
    s.ended_at = r.opt_text();
    s.model = r.opt_text();
    s.decision = r.opt_text();
    if (s.decision) s.passed = *s.decision == "pass";
    s.certificate = r.opt_text();
    out.push_back(std::move(s));
  }
  return out;
}

int64_t Store::count_runs(const std::optional<std::string>& dut_serial) {
  constexpr const char* op = "count_runs";
  Use q(dut_serial ? impl_->stmt(op, "SELECT count(*) FROM runs WHERE dut_serial = ?1")
                   : impl_->stmt(op, "SELECT count(*) FROM runs WHERE ?1 IS NULL"),
        op);
  q->bind(dut_serial);
  q->step();
  return Row(*q).integer();
}

std::vector<HistoryRecord> Store::history(const std::string& dut_serial, const std::string& model,
                                          std::size_t limit) {
  constexpr const char* op = "history";
  Use q(impl_->stmt(op,
                    "SELECT r.id, r.started_at, (SELECT value FROM station WHERE key = 'id'), "
                    "r.ended_at, f.parameters_json, "
                    "(SELECT v.decision FROM validations v WHERE v.fit_id = f.id "
                    " ORDER BY v.id DESC LIMIT 1), "
                    "c.number "
                    "FROM runs r "
                    "JOIN fits f ON f.id = (SELECT max(id) FROM fits WHERE run_id = r.id "
                    "                       AND model = ?2) "
                    "LEFT JOIN certificates c ON c.run_id = r.id "
                    "WHERE r.dut_serial = ?1 AND r.purpose = 'calibration' "
                    "AND r.status = 'completed' "
                    "ORDER BY r.started_at DESC, r.id DESC LIMIT ?3"),
        op);
  q->bind(dut_serial).bind(model).bind(static_cast<int64_t>(limit));
  std::vector<HistoryRecord> out;
  while (q->step()) {
    Row r(*q);
    HistoryRecord h;
    h.run_id = r.integer();
    h.started_at = r.text();
    h.station = r.text();
    h.ended_at = r.opt_text();
    h.parameters_json = r.text();
    h.decision = r.opt_text();
    if (h.decision) h.passed = *h.decision == "pass";
    h.certificate = r.opt_text();
    out.push_back(std::move(h));
  }
  return out;
}

std::optional<CertificateRecord> Store::certificate(int64_t run_id) {
  constexpr const char* op = "certificate";
  Use q(impl_->stmt(op,
                    "SELECT sequence, run_id, number, issued_at FROM certificates "
                    "WHERE run_id = ?"),
        op);
  q->bind(run_id);
  if (!q->step()) return std::nullopt;
  Row r(*q);
  CertificateRecord c;
  c.sequence = r.integer();
  c.run_id = r.integer();
  c.number = r.text();
  c.issued_at = r.text();
  return c;
}

std::vector<CertificateLogRecord> Store::certificate_log(int64_t run_id) {
  constexpr const char* op = "certificate_log";
  Use q(impl_->stmt(op,
                    "SELECT id, run_id, number, action, at, person, fit_id, amends, reason "
                    "FROM certificate_log WHERE run_id = ? ORDER BY id"),
        op);
  q->bind(run_id);
  std::vector<CertificateLogRecord> out;
  while (q->step()) {
    Row r(*q);
    CertificateLogRecord e;
    e.id = r.integer();
    e.run_id = r.integer();
    e.number = r.text();
    e.action = r.text();
    e.at = r.text();
    e.person = r.text();
    e.fit_id = r.opt_integer();
    e.amends = r.opt_text();
    e.reason = r.text();
    out.push_back(std::move(e));
  }
  return out;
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
                    "SELECT id, run_id, at, kind, message, value FROM events WHERE run_id = ? "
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
    e.kind = event_kind_of(r.text());
    e.message = r.text();
    e.value = r.opt_real();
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

std::vector<ValidationRecord> Store::validations(int64_t run_id) {
  constexpr const char* op = "validations";
  Use q(impl_->stmt(
            op, "SELECT " HB_VALIDATION_COLUMNS " FROM validations WHERE run_id = ? ORDER BY id"),
        op);
  q->bind(run_id);
  std::vector<ValidationRecord> out;
  while (q->step()) out.push_back(read_validation(*q));
  return out;
}

std::string Store::station_id() {
  constexpr const char* op = "station_id";
  Use q(impl_->stmt(op, "SELECT value FROM station WHERE key = 'id'"), op);
  if (!q->step()) throw DbError(op, "the station table has no id");
  return Row(*q).text();
}

std::string Store::book() {
  constexpr const char* op = "book";
  Use q(impl_->stmt(op, "SELECT value FROM station WHERE key = 'book'"), op);
  if (!q->step()) throw DbError(op, "the station table has no book");
  return Row(*q).text();
}

void Store::set_station_id(const std::string& id) {
  constexpr const char* op = "set_station_id";
  // The id keys the bench in the central store and appears in reports: a plain name.
  const bool plain =
      !id.empty() && id.size() <= 64 && std::all_of(id.begin(), id.end(), [](char c) {
        return std::isalnum(static_cast<unsigned char>(c)) || c == '-' || c == '_' || c == '.';
      });
  if (!plain)
    throw DbError(op, "station id '" + id +
                          "' is not a plain name (letters, digits, '-', '_', '.'; at most 64)");
  Use q(impl_->stmt(op, "UPDATE station SET value = ? WHERE key = 'id' AND value <> ?"), op);
  q->bind(id).bind(id).run();
}

std::optional<AnalysisInputsRecord> Store::analysis_inputs(int64_t run_id) {
  constexpr const char* op = "analysis_inputs";
  Use q(impl_->stmt(op,
                    "SELECT run_id, models, estimator, coil_constant_rel, orthogonality_deg, "
                    "residual_field_nT, reference_magnetometer_nT, sensor_repeatability_nT, "
                    "decision_rule, mounting_alignment_deg, homogeneity_rel, "
                    "coil_drift_rel_per_year, reference_age_years, temperature_scale_ppm_per_C, "
                    "temperature_offset_nT_per_C, temperature_range_C FROM analysis_inputs "
                    "WHERE run_id = ?"),
        op);
  q->bind(run_id);
  if (!q->step()) return std::nullopt;
  Row r(*q);
  AnalysisInputsRecord in;
  in.run_id = r.integer();
  const std::string models = r.text();
  for (std::size_t from = 0; from <= models.size();) {
    const std::size_t comma = std::min(models.find(',', from), models.size());
    in.models.push_back(models.substr(from, comma - from));
    from = comma + 1;
  }
  in.estimator = r.text();
  in.coil_constant_rel = r.real();
  in.orthogonality_deg = r.real();
  in.residual_field_nT = r.real();
  in.reference_magnetometer_nT = r.real();
  in.sensor_repeatability_nT = r.opt_real();
  in.decision_rule = r.text();
  in.mounting_alignment_deg = r.real();
  in.homogeneity_rel = r.real();
  in.coil_drift_rel_per_year = r.real();
  in.reference_age_years = r.real();
  in.temperature_scale_ppm_per_C = r.real();
  in.temperature_offset_nT_per_C = r.real();
  in.temperature_range_C = r.real();
  return in;
}

}  // namespace hb::db
