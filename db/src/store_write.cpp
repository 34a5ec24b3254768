// What a run writes: its row, its steps and samples, its events, fits and validations. Each
// call is one transaction.
#include <cstdio>

#include "store_impl.hpp"

namespace hb::db {

int64_t Store::create_run(const RunRecord& run) { return impl_->insert_run("create_run", run); }

void Store::begin_batch() {
  constexpr const char* op = "begin_batch";
  if (sqlite3_get_autocommit(impl_->db) == 0) throw DbError(op, "a transaction is already open");
  detail::exec(impl_->db, op, "BEGIN IMMEDIATE");
}

bool Store::in_batch() const { return sqlite3_get_autocommit(impl_->db) == 0; }

void Store::end_batch() {
  if (sqlite3_get_autocommit(impl_->db) != 0) return;
  detail::exec(impl_->db, "end_batch", "COMMIT");
}

void Store::finish_run(int64_t run_id, RunStatus status, const std::string& reason,
                       const std::string& ended_at) {
  constexpr const char* op = "finish_run";
  if (status == RunStatus::running) throw DbError(op, "a run cannot finish as running");
  Use q(impl_->stmt(op, "UPDATE runs SET status = ?, reason = ?, ended_at = ? WHERE id = ?"), op);
  // No reason is NULL, so `WHERE reason IS NULL` finds the runs that ended cleanly.
  q->bind(common::to_string(status));
  if (reason.empty()) {
    q->bind(std::nullopt);
  } else {
    q->bind(reason);
  }
  if (q->bind(ended_at).bind(run_id).run() == 0) {
    throw DbError(op, "there is no run " + std::to_string(run_id));
  }
}

void Store::add_event(int64_t run_id, EventKind kind, const std::string& message,
                      const std::string& at, std::optional<double> value) {
  impl_->insert_event("add_event", run_id, common::to_string(kind), message, at, value);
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
                    "max_modulus_nT, vectors_json, decision_rule, decision) "
                    "VALUES (?, ?, ?, ?, ?, ?, ?, ?, ?, ?, ?, ?)"),
        op);
  q->bind(v.fit_id).bind(v.run_id).bind(v.model).bind(v.created_at).bind(v.limit_per_axis_nT);
  q->bind(v.passed).bind(v.max_axis_error_nT).bind(v.mean_modulus_nT).bind(v.max_modulus_nT);
  q->bind(v.vectors_json).bind(v.decision_rule).bind(v.decision).run();
  return sqlite3_last_insert_rowid(impl_->db);
}

namespace {

// The next number of a series, counted on from its last: the counter only ever goes up, so a
// number is never given twice. Inside the caller's transaction.
// A template only so that it need not name the store's private Impl.
template <class Impl>
std::string next_certificate_number(Impl& impl, const char* op, const std::string& prefix,
                                    CertificateSeries series) {
  // Each series has its own counter, which only ever goes up.
  const char* counter = series == CertificateSeries::simulated     ? "last simulated certificate"
                        : series == CertificateSeries::coil_system ? "last coil calibration"
                        : series == CertificateSeries::simulated_coil_system
                            ? "last simulated coil calibration"
                            : "last certificate";
  {
    Use q(impl.stmt(op, "UPDATE station SET value = CAST(value AS INTEGER) + 1 WHERE key = ?"), op);
    q->bind(std::string(counter)).run();
  }
  Use q(impl.stmt(op, "SELECT CAST(value AS INTEGER) FROM station WHERE key = ?"), op);
  q->bind(std::string(counter));
  if (!q->step()) throw DbError(op, std::string("the station table has no '") + counter + "'");
  char digits[32];
  std::snprintf(digits, sizeof digits, "%06lld", static_cast<long long>(Row(*q).integer()));
  return prefix + digits;
}

template <class Impl>
int64_t insert_log(Impl& impl, const char* op, const CertificateLogRecord& e) {
  Use q(impl.stmt(op,
                  "INSERT INTO certificate_log (run_id, number, action, at, person, fit_id, "
                  "amends, reason) VALUES (?, ?, ?, ?, ?, ?, ?, ?)"),
        op);
  q->bind(e.run_id).bind(e.number).bind(e.action).bind(e.at).bind(e.person).bind(e.fit_id);
  q->bind(e.amends).bind(e.reason).run();
  return sqlite3_last_insert_rowid(impl.db);
}

}  // namespace

CertificateRecord Store::issue_certificate(int64_t run_id, const std::string& prefix,
                                           CertificateSeries series, const std::string& issued_at) {
  constexpr const char* op = "issue_certificate";
  Transaction tx(impl_->db, op);
  if (auto existing = certificate(run_id)) return *existing;
  if (!impl_->run_status(op, run_id))
    throw DbError(op, "there is no run " + std::to_string(run_id));
  const std::string number = next_certificate_number(*impl_, op, prefix, series);
  {
    Use q(impl_->stmt(op, "INSERT INTO certificates (run_id, number, issued_at) VALUES (?, ?, ?)"),
          op);
    q->bind(run_id).bind(number).bind(issued_at).run();
  }
  const int64_t sequence = sqlite3_last_insert_rowid(impl_->db);
  tx.commit();
  return CertificateRecord{sequence, run_id, number, issued_at};
}

CertificateLogRecord Store::amend_certificate(const std::string& prefix, CertificateSeries series,
                                              CertificateLogRecord entry) {
  constexpr const char* op = "amend_certificate";
  Transaction tx(impl_->db, op);
  if (!certificate(entry.run_id))
    throw DbError(op, "run " + std::to_string(entry.run_id) + " has no certificate to amend");
  entry.number = next_certificate_number(*impl_, op, prefix, series);
  entry.id = insert_log(*impl_, op, entry);
  tx.commit();
  return entry;
}

int64_t Store::log_certificate(const CertificateLogRecord& entry) {
  constexpr const char* op = "log_certificate";
  if (entry.action != "draft" && entry.action != "issue")
    throw DbError(op, "a certificate is drafted or issued, not '" + entry.action + "'");
  return insert_log(*impl_, op, entry);
}

void Store::set_analysis_inputs(const AnalysisInputsRecord& in) {
  constexpr const char* op = "set_analysis_inputs";
  std::string models;
  for (const auto& m : in.models) {
    if (m.empty() || m.find(',') != std::string::npos)
      throw DbError(op, "a model name must be a non-empty word without commas: '" + m + "'");
    models += (models.empty() ? "" : ",") + m;
  }
  if (models.empty()) throw DbError(op, "no model to fit");
  Use q(impl_->stmt(op,
                    "INSERT OR REPLACE INTO analysis_inputs (run_id, models, estimator, "
                    "coil_constant_rel, orthogonality_deg, residual_field_nT, "
                    "reference_magnetometer_nT, sensor_repeatability_nT, decision_rule, "
                    "mounting_alignment_deg, homogeneity_rel, coil_drift_rel_per_year, "
                    "reference_age_years, temperature_scale_ppm_per_C, "
                    "temperature_offset_nT_per_C, temperature_range_C) "
                    "VALUES (?, ?, ?, ?, ?, ?, ?, ?, ?, ?, ?, ?, ?, ?, ?, ?)"),
        op);
  q->bind(in.run_id).bind(models).bind(in.estimator).bind(in.coil_constant_rel);
  q->bind(in.orthogonality_deg).bind(in.residual_field_nT).bind(in.reference_magnetometer_nT);
  q->bind(in.sensor_repeatability_nT).bind(in.decision_rule).bind(in.mounting_alignment_deg);
  q->bind(in.homogeneity_rel).bind(in.coil_drift_rel_per_year).bind(in.reference_age_years);
  q->bind(in.temperature_scale_ppm_per_C).bind(in.temperature_offset_nT_per_C);
  q->bind(in.temperature_range_C).run();
}

}  // namespace hb::db
