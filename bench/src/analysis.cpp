#include "hb/bench/analysis.hpp"

#include <algorithm>
#include <cmath>
#include <map>

#include "hb/bench/errors.hpp"
#include "hb/bench/report.hpp"
#include "hb/bench/version.hpp"
#include "hb/calib/fit.hpp"
#include "hb/calib/step_stats.hpp"
#include "hb/calib/validation.hpp"
#include "stored_json.hpp"

namespace hb::bench {

using detail::to_eigen;

std::vector<RecordedDwell> recorded_dwells(db::RunReader& store, int64_t run_id) {
  std::vector<RecordedDwell> out;
  for (const auto& step : store.steps(run_id)) {
    if (step.kind != "dwell" || step.status != "completed") continue;
    const auto role = calib::role_from_string(step.role);
    if (!role) continue;
    std::vector<calib::Vec3> valid;
    std::size_t invalid = 0;
    for (const auto& s : store.samples(run_id, step.idx)) {
      if (s.valid)
        valid.push_back(to_eigen(s.field_nT));
      else
        ++invalid;
    }
    RecordedDwell d{step, {}};
    d.observation.role = *role;
    d.observation.applied_nT = to_eigen(step.field_nT);
    d.observation.stats = calib::step_stats(valid, invalid);
    d.observation.session = step.session ? static_cast<int>(*step.session) : -1;
    out.push_back(std::move(d));
  }
  return out;
}

namespace {

FitSummary summary(const calib::FitResult& r) {
  const auto& c = r.calibration;
  FitSummary f;
  f.B0_nT = c.B0_nT();
  f.b_nT = c.b_nT();
  f.b_ij_nT = c.b_ij_nT();
  f.A = c.A();
  f.B0_sigma_nT = r.B0_sigma_nT;
  f.b_sigma_nT = r.b_sigma_nT;
  f.b_ij_sigma_nT = r.b_ij_sigma_nT;
  f.A_sigma = r.A_sigma;
  f.session_means_nT = r.session_means_nT;
  f.session_spread_sd_nT = r.session_spread_sd_nT;
  f.cond_A = c.cond_A();
  f.residual_rms_nT = r.residual_rms_nT;
  f.residual_rms_axis_nT = r.residual_rms_axis_nT;
  if (std::isfinite(r.loo_cv_rms_nT)) f.loo_cv_rms_nT = r.loo_cv_rms_nT;
  f.n_steps = r.n_steps_used;
  return f;
}

struct ValidationItem {
  calib::Vec3 true_nT;
  calib::Vec3 measured_nT;
  double limit_per_axis_nT;
};

// Each vector against the limit of its own validate step (a recipe may hold several); the
// run's figures are over all of them and its limit, for the Table-1 heading, the strictest.
calib::ValidationResult validate_each(const calib::Calibration& c,
                                      const std::vector<ValidationItem>& items) {
  calib::ValidationResult all;
  all.passed = !items.empty();
  all.limit_per_axis_nT = items.empty() ? 0.0 : items.front().limit_per_axis_nT;
  double modulus_sum = 0.0;
  for (const auto& item : items) {
    const auto one = calib::validate(c, {{item.true_nT, item.measured_nT}}, item.limit_per_axis_nT);
    all.vectors.push_back(one.vectors.front());
    all.passed = all.passed && one.passed;
    all.limit_per_axis_nT = std::min(all.limit_per_axis_nT, item.limit_per_axis_nT);
    all.max_axis_error_nT = std::max(all.max_axis_error_nT, one.max_axis_error_nT);
    all.max_modulus_nT = std::max(all.max_modulus_nT, one.max_modulus_nT);
    modulus_sum += one.vectors.front().error_modulus_nT;
  }
  if (!items.empty()) all.mean_modulus_nT = modulus_sum / static_cast<double>(items.size());
  return all;
}

std::vector<ValidationRow> validation_rows(const calib::ValidationResult& v,
                                           const std::vector<ValidationItem>& items) {
  std::vector<ValidationRow> rows;
  for (std::size_t k = 0; k < v.vectors.size(); ++k) {
    const auto& x = v.vectors[k];
    ValidationRow row;
    row.true_nT = x.true_nT;
    row.measured_nT = x.measured_nT;
    row.corrected_nT = x.corrected_nT;
    row.error_nT = x.error_nT;
    row.error_modulus_nT = x.error_modulus_nT;
    row.limit_per_axis_nT = items[k].limit_per_axis_nT;
    row.passed = x.passed;
    rows.push_back(row);
  }
  return rows;
}

}  // namespace

std::vector<ModelOutcome> analyse_run(db::Store& store, int64_t run_id,
                                      const std::vector<std::string>& models,
                                      const std::string& now_iso) {
  const auto data = recorded_dwells(store, run_id);
  std::vector<calib::Observation> observations;
  std::vector<ValidationItem> validation;
  for (const auto& d : data) {
    observations.push_back(d.observation);
    if (d.observation.role == calib::Role::validation)
      validation.push_back({d.observation.applied_nT, d.observation.stats.mean_nT,
                            d.step.limit_per_axis_nT.value_or(0.0)});
  }
  std::vector<ModelOutcome> out;
  for (const auto& name : models) {
    const auto model = calib::model_from_string(name);
    if (!model) throw InputError("unknown model '" + name + "' (" + calib::known_models() + ")");
    const auto result = calib::fit(*model, observations);
    db::FitRecord f;
    f.run_id = run_id;
    f.model = name;
    f.created_at = now_iso;
    f.software_version = software_identity();
    f.parameters_json = summary(result).to_json().dump();
    for (int i = 0; i < 3; ++i)
      f.B0_nT[static_cast<std::size_t>(i)] = result.calibration.B0_nT()[i];
    if (*model == calib::Model::paper) {
      db::Vec3 b{};
      for (int i = 0; i < 3; ++i) b[static_cast<std::size_t>(i)] = result.calibration.b_nT()[i];
      f.b_nT = b;
    }
    f.cond_A = result.calibration.cond_A();
    ModelOutcome o;
    o.model = name;
    o.fit_id = store.add_fit(f);
    if (!validation.empty()) {
      const auto v = validate_each(result.calibration, validation);
      db::ValidationRecord r;
      r.fit_id = o.fit_id;
      r.run_id = run_id;
      r.model = name;
      r.created_at = now_iso;
      r.limit_per_axis_nT = v.limit_per_axis_nT;
      r.passed = v.passed;
      r.max_axis_error_nT = v.max_axis_error_nT;
      r.mean_modulus_nT = v.mean_modulus_nT;
      r.max_modulus_nT = v.max_modulus_nT;
      r.vectors_json = detail::validation_rows_json(validation_rows(v, validation)).dump();
      store.add_validation(r);
      o.validated = true;
      o.passed = v.passed;
    }
    out.push_back(std::move(o));
  }
  return out;
}

}  // namespace hb::bench
