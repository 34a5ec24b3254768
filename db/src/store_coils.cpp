// The coil-system calibration's rows (schema version 8): its sweep, its document and number,
// and the standards each run rests on, which `bench trace` follows back.
#include "store_impl.hpp"

namespace hb::db {

void Store::add_coil_points(int64_t run_id, const std::vector<CoilPointRecord>& points) {
  constexpr const char* op = "add_coil_points";
  Transaction tx(impl_->db, op);
  for (const auto& p : points) {
    Use q(impl_->stmt(op,
                      "INSERT INTO coil_points (run_id, idx, axis, set_A, samples, current_x_A, "
                      "current_y_A, current_z_A, current_sd_x_A, current_sd_y_A, current_sd_z_A, "
                      "field_x_nT, field_y_nT, field_z_nT, field_sd_x_nT, field_sd_y_nT, "
                      "field_sd_z_nT) VALUES (?, ?, ?, ?, ?, ?, ?, ?, ?, ?, ?, ?, ?, ?, ?, ?, ?)"),
          op);
    q->bind(run_id).bind(p.idx).bind(p.axis).bind(p.set_A).bind(p.samples);
    q->bind(p.current_A).bind(p.current_sd_A).bind(p.field_nT).bind(p.field_sd_nT).run();
  }
  tx.commit();
}

std::vector<CoilPointRecord> Store::coil_points(int64_t run_id) {
  constexpr const char* op = "coil_points";
  Use q(impl_->stmt(op,
                    "SELECT idx, axis, set_A, samples, current_x_A, current_y_A, current_z_A, "
                    "current_sd_x_A, current_sd_y_A, current_sd_z_A, field_x_nT, field_y_nT, "
                    "field_z_nT, field_sd_x_nT, field_sd_y_nT, field_sd_z_nT "
                    "FROM coil_points WHERE run_id = ? ORDER BY idx"),
        op);
  q->bind(run_id);
  std::vector<CoilPointRecord> out;
  while (q->step()) {
    Row r(*q);
    CoilPointRecord p;
    p.run_id = run_id;
    p.idx = static_cast<int>(r.integer());
    p.axis = static_cast<int>(r.integer());
    p.set_A = r.real();
    p.samples = r.integer();
    for (auto* v : {&p.current_A, &p.current_sd_A, &p.field_nT, &p.field_sd_nT})
      for (double& x : *v) x = r.real();
    out.push_back(p);
  }
  return out;
}

void Store::set_coil_calibration(const CoilCalibrationRecord& c) {
  constexpr const char* op = "set_coil_calibration";
  Use q(impl_->stmt(op,
                    "INSERT INTO coil_calibrations (run_id, number, station_id, calibrated_at, "
                    "due, reference_certificate, document_json) VALUES (?, ?, ?, ?, ?, ?, ?)"),
        op);
  q->bind(c.run_id).bind(c.number).bind(c.station_id).bind(c.calibrated_at).bind(c.due);
  q->bind(c.reference_certificate).bind(c.document_json).run();
}

namespace {

CoilCalibrationRecord read_coil_calibration(Row r) {
  CoilCalibrationRecord c;
  c.run_id = r.integer();
  c.number = r.text();
  c.station_id = r.text();
  c.calibrated_at = r.text();
  c.due = r.text();
  c.reference_certificate = r.text();
  c.document_json = r.text();
  return c;
}

#define HB_COIL_CALIBRATION_COLUMNS \
  "run_id, number, station_id, calibrated_at, due, reference_certificate, document_json"

}  // namespace

std::optional<CoilCalibrationRecord> Store::coil_calibration(const std::string& number) {
  constexpr const char* op = "coil_calibration";
  Use q(impl_->stmt(
            op, "SELECT " HB_COIL_CALIBRATION_COLUMNS " FROM coil_calibrations WHERE number = ?"),
        op);
  q->bind(number);
  if (!q->step()) return std::nullopt;
  return read_coil_calibration(Row(*q));
}

std::optional<CoilCalibrationRecord> Store::coil_calibration_of_run(int64_t run_id) {
  constexpr const char* op = "coil_calibration_of_run";
  Use q(impl_->stmt(
            op, "SELECT " HB_COIL_CALIBRATION_COLUMNS " FROM coil_calibrations WHERE run_id = ?"),
        op);
  q->bind(run_id);
  if (!q->step()) return std::nullopt;
  return read_coil_calibration(Row(*q));
}

void Store::set_run_traceability(const RunTraceabilityRecord& t) {
  constexpr const char* op = "set_run_traceability";
  Use q(impl_->stmt(op,
                    "INSERT OR REPLACE INTO run_traceability (run_id, coil_calibration, "
                    "reference_certificate) VALUES (?, ?, ?)"),
        op);
  q->bind(t.run_id).bind(t.coil_calibration).bind(t.reference_certificate).run();
}

std::optional<RunTraceabilityRecord> Store::run_traceability(int64_t run_id) {
  constexpr const char* op = "run_traceability";
  Use q(impl_->stmt(op,
                    "SELECT coil_calibration, reference_certificate FROM run_traceability "
                    "WHERE run_id = ?"),
        op);
  q->bind(run_id);
  if (!q->step()) return std::nullopt;
  Row r(*q);
  RunTraceabilityRecord t;
  t.run_id = run_id;
  t.coil_calibration = r.opt_text();
  t.reference_certificate = r.opt_text();
  return t;
}

std::vector<TracedCertificate> Store::trace(const std::string& number) {
  constexpr const char* op = "trace";
  // The standards that rest on `number`: itself, and the coil calibrations made with it when
  // it is a reference certificate; then every certificate whose run names one of them.
  Use q(impl_->stmt(op,
                    "WITH standards (number) AS ("
                    "  SELECT ?1 UNION"
                    "  SELECT number FROM coil_calibrations WHERE reference_certificate = ?1) "
                    "SELECT c.number, r.id, r.dut_serial, r.recipe_name, c.issued_at, "
                    "  coalesce(t.coil_calibration, t.reference_certificate) "
                    "FROM run_traceability t JOIN runs r ON r.id = t.run_id "
                    "JOIN certificates c ON c.run_id = r.id "
                    "WHERE t.coil_calibration IN (SELECT number FROM standards) "
                    "   OR t.reference_certificate IN (SELECT number FROM standards) "
                    "ORDER BY c.number"),
        op);
  q->bind(number);
  std::vector<TracedCertificate> out;
  while (q->step()) {
    Row r(*q);
    TracedCertificate t;
    t.number = r.text();
    t.run_id = r.integer();
    t.dut_serial = r.text();
    t.recipe_name = r.text();
    t.issued_at = r.text();
    t.via = r.text();
    out.push_back(t);
  }
  return out;
}

}  // namespace hb::db
