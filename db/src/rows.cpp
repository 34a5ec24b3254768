// Store rows into records: one reader per table, taking the columns in the order of the
// HB_*_COLUMNS lists.
#include <bit>
#include <cmath>

#include "store_impl.hpp"

namespace hb::db::detail {

// A NULL in a REAL column that may hold a reading is the NaN SQLite could not store.
double real_or_nan(Row& r) {
  auto v = r.opt_real();
  return v ? *v : std::nan("");
}

Vec3 vec3_or_nan(Row& r) {
  Vec3 v;
  for (double& c : v) c = real_or_nan(r);
  return v;
}

std::optional<Vec3> opt_vec3_or_nan(Row& r) {
  std::array<std::optional<double>, 3> c{r.opt_real(), r.opt_real(), r.opt_real()};
  if (!c[0] && !c[1] && !c[2]) return std::nullopt;
  const double nan = std::nan("");
  return Vec3{c[0].value_or(nan), c[1].value_or(nan), c[2].value_or(nan)};
}

std::string step_name(int64_t run_id, int idx) {
  return "step " + std::to_string(idx) + " of run " + std::to_string(run_id);
}

RunRecord read_run(const Statement& s) {
  Row r(s);
  RunRecord run;
  run.id = r.integer();
  run.uuid = r.text();
  run.recipe_name = r.text();
  run.recipe_text = r.text();
  run.recipe_sha256 = r.text();
  run.config_json = r.text();
  run.coil_model = r.text();
  run.coil_serial = r.text();
  run.coil_firmware = r.text();
  run.mag_model = r.text();
  run.mag_serial = r.text();
  run.mag_firmware = r.text();
  run.dut_serial = r.text();
  run.operator_name = r.text();
  run.software_version = r.text();
  if (auto seed = r.opt_integer()) run.seed = std::bit_cast<uint64_t>(*seed);
  run.started_at = r.text();
  run.ended_at = r.opt_text();
  run.status = run_status_of(r.text());
  run.reason = r.opt_text();
  run.owner_pid = r.opt_integer();
  run.lease_until = r.opt_text();
  run.purpose = r.text();
  run.customer = r.text();
  run.station = r.text();
  return run;
}

StepRecord read_step(const Statement& s) {
  Row r(s);
  StepRecord step;
  step.id = r.integer();
  step.run_id = r.integer();
  step.idx = static_cast<int>(r.integer());
  step.kind = r.text();
  step.role = r.text();
  step.label = r.text();
  step.source = r.text();
  step.field_nT = r.vec3();
  step.settle_s = r.real();
  step.samples_planned = r.integer();
  step.tolerance_nT = r.real();
  step.session = r.opt_integer();
  step.limit_per_axis_nT = r.opt_real();
  step.readback_start_nT = opt_vec3_or_nan(r);
  step.readback_end_nT = opt_vec3_or_nan(r);
  step.status = step_status_of(r.text());
  step.started_at = r.opt_text();
  step.ended_at = r.opt_text();
  step.n_valid = r.integer();
  step.n_invalid = r.integer();
  step.power_session = r.opt_integer();
  return step;
}

FitRecord read_fit(const Statement& s) {
  Row r(s);
  FitRecord fit;
  fit.id = r.integer();
  fit.run_id = r.integer();
  fit.model = r.text();
  fit.created_at = r.text();
  fit.software_version = r.text();
  fit.parameters_json = r.text();
  fit.B0_nT = vec3_or_nan(r);
  fit.b_nT = opt_vec3_or_nan(r);
  fit.cond_A = r.opt_real();
  return fit;
}

ValidationRecord read_validation(const Statement& s) {
  Row r(s);
  ValidationRecord v;
  v.id = r.integer();
  v.fit_id = r.integer();
  v.run_id = r.integer();
  v.model = r.text();
  v.created_at = r.text();
  v.limit_per_axis_nT = r.real();
  v.passed = r.boolean();
  v.max_axis_error_nT = real_or_nan(r);
  v.mean_modulus_nT = real_or_nan(r);
  v.max_modulus_nT = real_or_nan(r);
  v.vectors_json = r.text();
  v.decision_rule = r.text();
  v.decision = r.text();
  return v;
}

}  // namespace hb::db::detail

namespace hb::db {

RunStatus run_status_of(std::string_view word) {
  if (const auto s = common::run_status_from_string(word)) return *s;
  throw DbError("read", "unknown run status '" + std::string(word) + "'");
}

StepStatus step_status_of(std::string_view word) {
  if (const auto s = common::step_status_from_string(word)) return *s;
  throw DbError("read", "unknown step status '" + std::string(word) + "'");
}

EventKind event_kind_of(std::string_view word) {
  if (const auto k = common::event_kind_from_string(word)) return *k;
  throw DbError("read", "unknown event kind '" + std::string(word) + "'");
}

}  // namespace hb::db
