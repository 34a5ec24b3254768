#include "hb/analysis/analyse.hpp"

#include <algorithm>
#include <cmath>
#include <map>
#include <set>

#include <fmt/format.h>

#include "hb/analysis/document_json.hpp"
#include "hb/analysis/thermal.hpp"
#include "hb/calib/fit.hpp"
#include "hb/calib/step_stats.hpp"
#include "hb/calib/validation.hpp"
#include "hb/common/errors.hpp"
#include "hb/common/version.hpp"
#include "hb/instruments/sensor_catalog.hpp"

namespace hb::analysis {

using calib::to_vec3;

namespace {

// The count a dwell's readings were rounded to: the sensor's, when every reading is a whole
// number of its counts (a real HMR2300's always are; a simulated sensor may be set not to
// round); otherwise 0, and then the run's readings are not taken as rounded.
double quantum_of(const std::vector<calib::Vec3>& samples, double counts_nT) {
  if (!(counts_nT > 0.0)) return 0.0;
  for (const auto& v : samples)
    for (int i = 0; i < 3; ++i) {
      const double c = v(i) / counts_nT;
      if (std::abs(c - std::round(c)) > 1e-6) return 0.0;
    }
  return counts_nT;
}

}  // namespace

std::vector<RecordedDwell> recorded_dwells(db::RunReader& store, int64_t run_id) {
  std::vector<RecordedDwell> out;
  double counts_nT = 0.0;
  if (const auto run = store.run(run_id))
    if (const auto* facts = instruments::find_sensor_model(run->mag_model))
      counts_nT = facts->nT_per_count;
  // A version-1 store has no power session per step: the stored power cycles give it.
  int counted_power_session = 0;
  for (const auto& step : store.steps(run_id)) {
    if (step.kind == "power_cycle") ++counted_power_session;
    if (step.kind != "dwell" || step.status != db::StepStatus::completed) continue;
    const auto role = calib::role_from_string(step.role);
    if (!role) continue;
    std::vector<calib::Vec3> valid;
    std::vector<double> times;
    std::size_t invalid = 0;
    for (const auto& s : store.samples(run_id, step.idx)) {
      if (s.valid) {
        valid.push_back(to_vec3(s.field_nT));
        times.push_back(s.t_s);
      } else {
        ++invalid;
      }
    }
    RecordedDwell d{step, {}, {}};
    d.observation.role = *role;
    d.observation.applied_nT = to_vec3(step.field_nT);
    d.observation.stats = calib::step_stats(valid, invalid);
    if (quantum_of(valid, counts_nT) == 0.0) counts_nT = 0.0;
    if (*role == calib::Role::zero_field) d.series = {std::move(times), std::move(valid)};
    d.observation.session = step.session ? static_cast<int>(*step.session) : -1;
    d.observation.power_session =
        step.power_session ? static_cast<int>(*step.power_session) : counted_power_session;
    d.observation.step = step.idx;
    out.push_back(std::move(d));
  }
  std::vector<calib::StepStats*> stats;
  for (auto& d : out) stats.push_back(&d.observation.stats);
  calib::account_for_rounding(stats, counts_nT);
  return out;
}

namespace {

Decomposition decomposition(const calib::Decomposition& d) {
  return {d.scale, d.non_orthogonality_deg, d.misalignment_deg};
}

// The budget as stored: the sources grouped by family (the nine lines are one "line fits"),
// each with the smallest dof of its members, so a document stays small and a later U from it
// (bench correct) is never narrower than the analysis's.
std::vector<BudgetSource> budget_families(const std::vector<calib::CovarianceComponent>& parts) {
  auto family = [](const std::string& source) -> std::string {
    for (const char* prefix :
         {"line ", "affine fit", "zero-field mean of power session",
          "power-up offset of the session", "coil constant", "orthogonality", "residual field",
          "field homogeneity and position", "coil-constant drift", "mounting alignment",
          "temperature: gain", "temperature: offset"}) {
      if (source.rfind(prefix, 0) != 0) continue;
      const std::string p = prefix;
      if (p == "line ") return "line fits";
      if (p == "affine fit") return "affine fits";
      if (p == "zero-field mean of power session") return "zero-field means of the sweep sessions";
      if (p == "power-up offset of the session") return "power-up offset of the sweep sessions";
      return p;
    }
    return source;
  };
  std::vector<BudgetSource> out;
  for (const auto& c : parts) {
    const std::string name = family(c.source);
    auto it = std::find_if(out.begin(), out.end(), [&](const auto& b) { return b.source == name; });
    if (it == out.end()) {
      out.push_back({name,
                     std::string(1, c.type),
                     std::nullopt,
                     Eigen::Matrix<double, 21, 21>::Zero(),
                     {},
                     c.group});
      it = out.end() - 1;
    }
    it->covariance += c.covariance;
    if (std::isfinite(c.dof)) it->dof = it->dof ? std::min(*it->dof, c.dof) : c.dof;
    for (int p : c.undetermined)
      if (std::find(it->undetermined.begin(), it->undetermined.end(), p) == it->undetermined.end())
        it->undetermined.push_back(p);
  }
  return out;
}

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

  f.estimator = r.estimator;
  const auto budget = calib::parameter_budget(c.A(), r.components);
  f.decomposition = decomposition(calib::decompose(c.A()));
  f.decomposition_sigma = decomposition(budget.decomposition.u);
  f.expanded = parameter_figures(budget.U, budget.decomposition.U);
  f.coverage_factors = parameter_figures(budget.k, budget.decomposition.k);
  f.degrees_of_freedom = parameter_figures(budget.dof, budget.decomposition.dof);
  f.budget = budget_families(r.components);
  Repeatability rep;
  rep.sd_nT = r.repeatability_sd_nT;
  if (std::isfinite(r.repeatability_dof)) rep.dof = r.repeatability_dof;
  rep.source = !r.repeatability_sd_nT ? "not determined"
               : rep.dof              ? "zero-field sessions"
                                      : "station";
  f.repeatability = rep;
  f.noise = NoiseFigures{r.sample_sd_nT, r.sample_sd_dof, std::nullopt};
  for (const auto& d : r.diagnostics)
    f.diagnostics.push_back(
        {d.code, d.message, d.step >= 0 ? std::optional<int>(d.step) : std::nullopt});
  return f;
}

struct ValidationItem {
  calib::Vec3 true_nT;
  calib::Vec3 measured_nT;
  double limit_per_axis_nT;
  calib::StepStats stats;
  bool in_session = false;
  // A thermal run's: the temperature model at the sensor's temperature of this dwell.
  std::optional<calib::Calibration> at_temperature;
  std::optional<double> temperature_C;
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
    const auto one = calib::validate(item.at_temperature ? *item.at_temperature : c,
                                     {{item.true_nT, item.measured_nT}}, item.limit_per_axis_nT);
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

// The corrected vector's expanded uncertainty: the calibration's parameters, the vector's own
// noise (its dwell's sem, N − 1 dof) and the power-up repeatability a user meets.
std::optional<Vec3> vector_U(const calib::FitResult& fit, const ValidationItem& item) {
  const auto terms = calib::reading_terms(fit, item.stats.sem_nT.cwiseAbs2(),
                                          std::max(1.0, static_cast<double>(item.stats.n) - 1.0));
  const auto u =
      calib::correction_uncertainty(fit.calibration, fit.components, item.measured_nT, terms);
  Vec3 U;
  for (int c = 0; c < 3; ++c) {
    if (!u[static_cast<std::size_t>(c)].determined()) return std::nullopt;
    U(c) = u[static_cast<std::size_t>(c)].U;
  }
  return U;
}

std::vector<ValidationRow> validation_rows(const calib::ValidationResult& v,
                                           const std::vector<ValidationItem>& items,
                                           const calib::FitResult& fit, calib::DecisionRule rule) {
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
    row.U_nT = vector_U(fit, items[k]);
    row.decision = decide(rule, row.error_nT, row.U_nT, row.limit_per_axis_nT);
    row.passed = row.decision == Decision::pass;
    row.kind = items[k].in_session ? "in-session" : "after a fresh power-up";
    row.temperature_C = items[k].temperature_C;
    rows.push_back(row);
  }
  return rows;
}

// A sample at the sensor's full scale was clipped: the dwell's mean is wrong by an unknown
// amount, whatever its noise says. Such a zero-field or fit dwell is left out of the fits (a
// clipped mean would bend its line), a validation dwell is kept and flagged; returns the plan
// indices left out.
std::set<int> check_saturation(const std::vector<RecordedDwell>& dwells,
                               const std::string& sensor_model, std::vector<Diagnostic>& out) {
  std::set<int> excluded;
  const auto* facts = instruments::find_sensor_model(sensor_model);
  if (facts == nullptr) return excluded;
  const double limit = facts->full_scale_nT() - facts->nT_per_count / 2.0;
  for (const auto& d : dwells) {
    const auto& s = d.observation.stats;
    const double peak = std::max(s.max_nT.maxCoeff(), -s.min_nT.minCoeff());
    if (peak < limit) continue;
    const bool fitted =
        d.observation.role == calib::Role::zero_field || d.observation.role == calib::Role::fit;
    if (fitted) excluded.insert(d.step.idx);
    out.push_back({"saturation",
                   fmt::format("step {} ({}): a reading reached the {}'s full scale of ±{:.0f} nT; "
                               "its mean is clipped{}",
                               d.step.idx, d.step.label, sensor_model, facts->full_scale_nT(),
                               fitted ? ", so the step is left out of the fit" : ""),
                   d.step.idx});
  }
  return excluded;
}

}  // namespace

Saturation calibration_saturation(const std::vector<RecordedDwell>& dwells,
                                  const std::string& sensor_model) {
  Saturation s;
  std::vector<Diagnostic> found;
  const std::set<int> steps = check_saturation(dwells, sensor_model, found);
  s.steps.assign(steps.begin(), steps.end());
  if (s.steps.empty()) return s;
  const auto* facts = instruments::find_sensor_model(sensor_model);
  std::string labels;
  int shown = 0;
  for (const auto& d : dwells) {
    if (!steps.count(d.step.idx)) continue;
    if (shown++ == 3) {
      labels += ", …";
      break;
    }
    labels += (labels.empty() ? "" : ", ") + fmt::format("step {} ({})", d.step.idx, d.step.label);
  }
  s.text = fmt::format(
      "the sensor saturated: {} zero-field or fit dwell{} reached the {}'s full scale of ±{:.0f} "
      "nT ({}) and cannot be used; null the offset field or lower the levels, then run again",
      s.steps.size(), s.steps.size() == 1 ? "" : "s", sensor_model, facts->full_scale_nT(), labels);
  return s;
}

db::AnalysisInputsRecord to_record(int64_t run_id, const AnalysisInputs& in) {
  db::AnalysisInputsRecord r;
  r.run_id = run_id;
  for (const auto m : in.models) r.models.emplace_back(calib::to_string(m));
  r.estimator = calib::to_string(in.estimator);
  r.decision_rule = calib::to_string(in.decision_rule);
  r.coil_constant_rel = in.terms.coil_constant_rel;
  r.orthogonality_deg = in.terms.orthogonality_deg;
  r.residual_field_nT = in.terms.residual_field_nT;
  r.reference_magnetometer_nT = in.terms.reference_magnetometer_nT;
  r.sensor_repeatability_nT = in.terms.sensor_repeatability_nT;
  r.mounting_alignment_deg = in.terms.mounting_alignment_deg;
  r.homogeneity_rel = in.terms.homogeneity_rel;
  r.coil_drift_rel_per_year = in.terms.coil_drift_rel_per_year;
  r.reference_age_years = in.terms.reference_age_years;
  r.temperature_scale_ppm_per_C = in.terms.temperature_scale_ppm_per_C;
  r.temperature_offset_nT_per_C = in.terms.temperature_offset_nT_per_C;
  r.temperature_range_C = in.terms.temperature_range_C;
  return r;
}

AnalysisInputs from_record(const db::AnalysisInputsRecord& r) {
  AnalysisInputs in;
  for (const auto& name : r.models) {
    const auto m = calib::model_from_string(name);
    if (!m)
      throw common::InputError(
          fmt::format("run {}: its analysis names model '{}', which this "
                      "version does not know ({})",
                      r.run_id, name, calib::known_models()));
    in.models.push_back(*m);
  }
  const auto e = calib::estimator_from_string(r.estimator);
  if (!e)
    throw common::InputError(
        fmt::format("run {}: its analysis names estimator '{}', which this "
                    "version does not know ({})",
                    r.run_id, r.estimator, calib::known_estimators()));
  in.estimator = *e;
  const auto rule = calib::decision_rule_from_string(r.decision_rule);
  if (!rule)
    throw common::InputError(
        fmt::format("run {}: its analysis names decision rule '{}', which "
                    "this version does not know",
                    r.run_id, r.decision_rule));
  in.decision_rule = *rule;
  auto& t = in.terms;
  t.coil_constant_rel = r.coil_constant_rel;
  t.orthogonality_deg = r.orthogonality_deg;
  t.residual_field_nT = r.residual_field_nT;
  t.reference_magnetometer_nT = r.reference_magnetometer_nT;
  t.sensor_repeatability_nT = r.sensor_repeatability_nT;
  t.mounting_alignment_deg = r.mounting_alignment_deg;
  t.homogeneity_rel = r.homogeneity_rel;
  t.coil_drift_rel_per_year = r.coil_drift_rel_per_year;
  t.reference_age_years = r.reference_age_years;
  t.temperature_scale_ppm_per_C = r.temperature_scale_ppm_per_C;
  t.temperature_offset_nT_per_C = r.temperature_offset_nT_per_C;
  t.temperature_range_C = r.temperature_range_C;
  return in;
}

calib::FitOptions fit_options(calib::Estimator estimator, const UncertaintyTerms& u) {
  calib::FitOptions o;
  o.estimator = estimator;
  auto& t = o.station;
  t.coil_constant_rel = u.coil_constant_rel;
  t.orthogonality_deg = u.orthogonality_deg;
  t.residual_field_nT = u.residual_field_nT;
  t.reference_magnetometer_nT = u.reference_magnetometer_nT;
  t.sensor_repeatability_nT = u.sensor_repeatability_nT;
  t.mounting_alignment_deg = u.mounting_alignment_deg;
  t.homogeneity_rel = u.homogeneity_rel;
  // Bounds, with nothing known of where within them the truth lies: rectangular, a/√3.
  const double rectangular = 1.0 / std::sqrt(3.0);
  t.coil_drift_rel = u.coil_drift_rel_per_year * u.reference_age_years * rectangular;
  t.temperature_scale_rel =
      u.temperature_scale_ppm_per_C * 1e-6 * u.temperature_range_C * rectangular;
  t.temperature_offset_nT = u.temperature_offset_nT_per_C * u.temperature_range_C * rectangular;
  return o;
}

ParameterFigures parameter_figures(const calib::ParameterFigureSet& f,
                                   const calib::Decomposition& d) {
  return {f.B0_nT, f.b_nT, f.b_ij_nT, f.A, decomposition(d)};
}

std::vector<ModelOutcome> analyse_run(db::Store& store, int64_t run_id,
                                      const AnalysisInputs& inputs, const std::string& now_iso) {
  return analyse_run(store, run_id, inputs, now_iso, recorded_dwells(store, run_id));
}

std::vector<ModelOutcome> analyse_run(db::Store& store, int64_t run_id,
                                      const AnalysisInputs& inputs, const std::string& now_iso,
                                      const std::vector<RecordedDwell>& data) {
  const auto run = store.run(run_id);
  if (!run) throw common::NotFoundError(fmt::format("run {}: no such run", run_id));
  const calib::FitOptions options = fit_options(inputs.estimator, inputs.terms);
  std::vector<Diagnostic> run_diagnostics;
  const std::set<int> saturated = check_saturation(data, run->mag_model, run_diagnostics);
  std::vector<calib::Observation> observations;
  std::set<int> calibration_sessions;
  for (const auto& d : data) {
    if (saturated.count(d.step.idx)) continue;
    observations.push_back(d.observation);
    if (d.observation.role == calib::Role::zero_field || d.observation.role == calib::Role::fit)
      calibration_sessions.insert(d.observation.power_session);
  }
  std::vector<ValidationItem> validation;
  for (const auto& d : data)
    if (d.observation.role == calib::Role::validation)
      validation.push_back({d.observation.applied_nT, d.observation.stats.mean_nT,
                            d.step.limit_per_axis_nT.value_or(0.0), d.observation.stats,
                            calibration_sessions.count(d.observation.power_session) > 0,
                            std::nullopt, std::nullopt});
  std::vector<calib::NoiseSeries> zero_field;
  for (const auto& d : data)
    if (d.observation.role == calib::Role::zero_field && !saturated.count(d.step.idx))
      zero_field.push_back(d.series);
  const calib::NoiseCharacter noise_character = calib::characterise_noise(zero_field);
  // A thermal run: each plateau on its own, then the temperature model (thermal.hpp).
  const auto thermal = thermal_run(store.step_temperatures(run_id));
  std::vector<ModelOutcome> out;
  for (const auto model : inputs.models) {
    const std::string name = calib::to_string(model);
    std::optional<ThermalFit> tf;
    if (thermal) tf = fit_thermal(model, observations, *thermal, options);
    const auto result = tf ? tf->reference : calib::fit(model, observations, options);
    FitSummary fs = summary(result);
    std::vector<Vec3> fit_fields;
    for (const auto& o : observations)
      if (o.role == calib::Role::fit) fit_fields.push_back(o.applied_nT);
    fs.validity = validity_of(model, fit_fields);
    if (tf) {
      fs.tempco = tempco_summary(tf->tempco);
      fs.reference_C = tf->reference_C;
      fs.validity->temperature_C = std::pair{tf->tempco.min_C, tf->tempco.max_C};
      for (std::size_t k = 0, v = 0; k < data.size(); ++k) {
        if (data[k].observation.role != calib::Role::validation) continue;
        if (const auto t = thermal->dut_C_of_step.find(data[k].step.idx);
            t != thermal->dut_C_of_step.end()) {
          validation[v].at_temperature = tf->tempco.at(t->second);
          validation[v].temperature_C = t->second;
        }
        ++v;
      }
    }
    if (fs.noise) fs.noise->character = noise_character;
    fs.diagnostics.insert(fs.diagnostics.begin(), run_diagnostics.begin(), run_diagnostics.end());
    db::FitRecord f;
    f.run_id = run_id;
    f.model = name;
    f.created_at = now_iso;
    f.software_version = common::software_identity();
    f.parameters_json = fs.to_json().dump();
    f.B0_nT = calib::to_array3(result.calibration.B0_nT());
    if (model == calib::Model::paper) f.b_nT = calib::to_array3(result.calibration.b_nT());
    f.cond_A = result.calibration.cond_A();
    ModelOutcome o;
    o.model = model;
    o.fit_id = store.add_fit(f);
    if (!validation.empty()) {
      const auto v = validate_each(result.calibration, validation);
      const auto rows = validation_rows(v, validation, result, inputs.decision_rule);
      const Decision decision = *overall_decision(Validation{{}, rows});
      db::ValidationRecord r;
      r.fit_id = o.fit_id;
      r.run_id = run_id;
      r.model = name;
      r.created_at = now_iso;
      r.limit_per_axis_nT = v.limit_per_axis_nT;
      r.decision_rule = calib::to_string(inputs.decision_rule);
      r.decision = to_string(decision);
      r.passed = decision == Decision::pass;
      r.max_axis_error_nT = v.max_axis_error_nT;
      r.mean_modulus_nT = v.mean_modulus_nT;
      r.max_modulus_nT = v.max_modulus_nT;
      r.vectors_json = stored::validation_rows_json(rows).dump();
      store.add_validation(r);
      o.decision = decision;
    }
    out.push_back(std::move(o));
  }
  return out;
}

}  // namespace hb::analysis
