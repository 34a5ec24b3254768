#include "analysis.hpp"

#include <algorithm>
#include <cmath>
#include <map>

#include "errors.hpp"
#include "hb/calib/fit.hpp"
#include "hb/calib/step_stats.hpp"
#include "hb/calib/validation.hpp"

namespace hb::bench {

namespace {

using nlohmann::json;

constexpr const char* kDocumentFormat = "helmholtz-bench/calibration@1";

json vec_json(const calib::Vec3& v) { return json::array({v[0], v[1], v[2]}); }
json mat_json(const calib::Mat3& m) {
  json rows = json::array();
  for (int i = 0; i < 3; ++i) rows.push_back(json::array({m(i, 0), m(i, 1), m(i, 2)}));
  return rows;
}
calib::Vec3 to_eigen(const db::Vec3& v) { return {v[0], v[1], v[2]}; }

std::optional<calib::Role> role_of(const std::string& role) {
  if (role == "zero_field") return calib::Role::zero_field;
  if (role == "fit") return calib::Role::fit;
  if (role == "check") return calib::Role::check;
  if (role == "validation") return calib::Role::validation;
  return std::nullopt;
}

struct StepData {
  db::StepRecord step;
  calib::Observation observation;
};

// The completed dwells of a run with their statistics over the valid samples.
std::vector<StepData> load_observations(db::Store& store, int64_t run_id) {
  std::vector<StepData> out;
  for (const auto& step : store.steps(run_id)) {
    if (step.kind != "dwell" || step.status != "completed") continue;
    const auto role = role_of(step.role);
    if (!role) continue;
    std::vector<calib::Vec3> valid;
    std::size_t invalid = 0;
    for (const auto& s : store.samples(run_id, step.idx)) {
      if (s.valid)
        valid.push_back(to_eigen(s.field_nT));
      else
        ++invalid;
    }
    StepData d{step, {}};
    d.observation.role = *role;
    d.observation.applied_nT = to_eigen(step.field_nT);
    d.observation.stats = calib::step_stats(valid, invalid);
    d.observation.session = step.session ? static_cast<int>(*step.session) : -1;
    out.push_back(std::move(d));
  }
  return out;
}

json document(db::Store& store, int64_t run_id, const std::string& model_in,
              const std::vector<StepData>& data);

json fit_json(const calib::FitResult& r) {
  const auto& c = r.calibration;
  json params = {
      {"B0_nT", vec_json(c.B0_nT())}, {"b_nT", vec_json(c.b_nT())}, {"A", mat_json(c.A())}};
  if (c.b_ij_nT()) params["b_ij_nT"] = mat_json(*c.b_ij_nT());
  json sig = {{"B0_nT", vec_json(r.B0_sigma_nT)},
              {"b_nT", vec_json(r.b_sigma_nT)},
              {"b_ij_nT", mat_json(r.b_ij_sigma_nT)},
              {"A", mat_json(r.A_sigma)}};
  json sessions = json::array();
  for (const auto& m : r.session_means_nT) sessions.push_back(vec_json(m));
  json out = {
      {"parameters", params},
      {"uncertainties", sig},
      {"zero_field",
       {{"session_means_nT", sessions}, {"spread_sd_nT", vec_json(r.session_spread_sd_nT)}}},
      {"fit",
       {{"cond_A", c.cond_A()},
        {"residual_rms_nT", mat_json(r.residual_rms_nT)},
        {"residual_rms_axis_nT", vec_json(r.residual_rms_axis_nT)},
        {"loo_cv_rms_nT", std::isfinite(r.loo_cv_rms_nT) ? json(r.loo_cv_rms_nT) : json()},
        {"n_steps", r.n_steps_used}}}};
  return out;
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

json validation_json(const calib::ValidationResult& v, const std::vector<ValidationItem>& items) {
  json vectors = json::array();
  for (std::size_t k = 0; k < v.vectors.size(); ++k) {
    const auto& x = v.vectors[k];
    vectors.push_back({{"true_nT", vec_json(x.true_nT)},
                       {"measured_nT", vec_json(x.measured_nT)},
                       {"corrected_nT", vec_json(x.corrected_nT)},
                       {"error_nT", vec_json(x.error_nT)},
                       {"error_modulus_nT", x.error_modulus_nT},
                       {"limit_per_axis_nT", items[k].limit_per_axis_nT},
                       {"passed", x.passed}});
  }
  return vectors;
}

}  // namespace

std::vector<ModelOutcome> analyse_run(db::Store& store, int64_t run_id,
                                      const std::vector<std::string>& models,
                                      const std::string& now_iso) {
  const auto data = load_observations(store, run_id);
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
    if (!model) throw UsageError("unknown model '" + name + "' (paper, paper-no-b, affine)");
    const auto result = calib::fit(*model, observations);
    db::FitRecord f;
    f.run_id = run_id;
    f.model = name;
    f.created_at = now_iso;
    f.software_version = HB_VERSION;
    f.parameters_json = fit_json(result).dump();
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
      r.vectors_json = validation_json(v, validation).dump();
      store.add_validation(r);
      o.validated = true;
      o.passed = v.passed;
    }
    out.push_back(std::move(o));
  }
  for (auto& o : out) o.document = document(store, run_id, o.model, data);
  return out;
}

namespace {

json document(db::Store& store, int64_t run_id, const std::string& model_in,
              const std::vector<StepData>& data) {
  const auto run = store.run(run_id);
  if (!run) throw UsageError("run " + std::to_string(run_id) + ": no such run");
  const auto fits = store.fits(run_id);
  if (fits.empty())
    throw UsageError("run " + std::to_string(run_id) + " (" + run->status +
                     "): no calibration has been fitted for it");
  const std::string model = model_in.empty() ? fits.front().model : model_in;
  const auto fit = store.latest_fit(run_id, model);
  if (!fit) throw UsageError("run " + std::to_string(run_id) + ": no fit of model '" + model + "'");
  const json stored = json::parse(fit->parameters_json);
  json cfg = json::object();
  if (!run->config_json.empty()) cfg = json::parse(run->config_json);
  json doc = {
      {"format", kDocumentFormat},
      {"serial", run->dut_serial},
      {"model", model},
      {"parameters", stored.at("parameters")},
      {"uncertainties", stored.at("uncertainties")},
      {"zero_field", stored.at("zero_field")},
      {"fit", stored.at("fit")},
      {"run",
       {{"id", run->id},
        {"uuid", run->uuid},
        {"recipe", run->recipe_name},
        {"recipe_sha256", run->recipe_sha256},
        {"status", run->status},
        {"started", run->started_at},
        {"ended", run->ended_at ? json(*run->ended_at) : json()},
        {"operator", run->operator_name},
        {"software_version", run->software_version},
        {"seed", run->seed ? json(*run->seed) : json()},
        {"instruments",
         {{"coil",
           {{"model", run->coil_model},
            {"serial", run->coil_serial},
            {"firmware", run->coil_firmware}}},
          {"magnetometer",
           {{"model", run->mag_model},
            {"serial", run->mag_serial},
            {"firmware", run->mag_firmware}}}}},
        {"config", cfg}}},
  };
  doc["fit"]["id"] = fit->id;
  doc["fit"]["created_at"] = fit->created_at;
  doc["fit"]["software_version"] = fit->software_version;
  if (const auto v = store.latest_validation(run_id, model)) {
    doc["validation"] = {
        {"limit_per_axis_nT", v->limit_per_axis_nT}, {"passed", v->passed},
        {"max_axis_error_nT", v->max_axis_error_nT}, {"mean_modulus_nT", v->mean_modulus_nT},
        {"max_modulus_nT", v->max_modulus_nT},       {"vectors", json::parse(v->vectors_json)}};
  }
  // The run's other models, side by side (latest fit of each).
  json comparison = json::array();
  std::map<std::string, bool> seen;
  for (const auto& f : fits) {
    if (seen[f.model]) continue;
    seen[f.model] = true;
    json row = {{"model", f.model}};
    if (const auto v = store.latest_validation(run_id, f.model)) {
      row["passed"] = v->passed;
      row["max_axis_error_nT"] = v->max_axis_error_nT;
      row["mean_modulus_nT"] = v->mean_modulus_nT;
      row["max_modulus_nT"] = v->max_modulus_nT;
    }
    comparison.push_back(row);
  }
  doc["comparison"] = comparison;

  // Step means for the plots (paper Fig. 1 and Fig. 3, residuals).
  json steps = json::array();
  for (const auto& d : data) {
    const auto& st = d.observation.stats;
    steps.push_back(
        {{"index", d.step.idx},
         {"role", d.step.role},
         {"applied_nT", vec_json(d.observation.applied_nT)},
         {"mean_nT", vec_json(st.mean_nT)},
         {"sem_nT", vec_json(st.sem_nT)},
         {"n", st.n},
         {"n_invalid", st.n_invalid},
         {"session", d.observation.session >= 0 ? json(d.observation.session) : json()}});
  }
  doc["steps"] = steps;

  // The serial's history: this model's latest fit of every completed run, oldest first.
  json history = json::array();
  const auto runs = store.runs(run->dut_serial);
  for (auto it = runs.rbegin(); it != runs.rend(); ++it) {
    if (it->status != "completed") continue;
    const auto f = store.latest_fit(it->id, model);
    if (!f) continue;
    const json p = json::parse(f->parameters_json).at("parameters");
    json row = {{"run", it->id},
                {"started", it->started_at},
                {"B0_nT", p.at("B0_nT")},
                {"b_nT", p.at("b_nT")},
                {"A", p.at("A")}};
    if (const auto v = store.latest_validation(it->id, model)) row["passed"] = v->passed;
    history.push_back(row);
  }
  doc["history"] = history;
  return doc;
}

}  // namespace

json calibration_document(db::Store& store, int64_t run_id, const std::string& model) {
  return document(store, run_id, model, load_observations(store, run_id));
}

namespace {

calib::Vec3 read_vec(const json& j, const std::string& file, const std::string& path) {
  if (!j.is_array() || j.size() != 3)
    throw UsageError(file + ": " + path + ": must be an array of 3 numbers");
  calib::Vec3 v;
  for (int i = 0; i < 3; ++i) {
    const auto& e = j[static_cast<std::size_t>(i)];
    if (!e.is_number() || !std::isfinite(e.get<double>()))
      throw UsageError(file + ": " + path + "[" + std::to_string(i) + "]: must be a finite number");
    v[i] = e.get<double>();
  }
  return v;
}

calib::Mat3 read_mat(const json& j, const std::string& file, const std::string& path) {
  if (!j.is_array() || j.size() != 3)
    throw UsageError(file + ": " + path + ": must be a 3×3 array of numbers");
  calib::Mat3 m;
  for (int i = 0; i < 3; ++i)
    m.row(i) = read_vec(j[static_cast<std::size_t>(i)], file, path + "[" + std::to_string(i) + "]")
                   .transpose();
  return m;
}

}  // namespace

calib::Calibration calibration_from_document(const json& doc, const std::string& file,
                                             const std::string& model_override) {
  if (!doc.is_object()) throw UsageError(file + ": (document): must be a JSON object");
  std::string model_name = model_override;
  if (model_name.empty()) {
    if (!doc.contains("model") || !doc["model"].is_string())
      throw UsageError(file + ": model: missing (or give --model)");
    model_name = doc["model"].get<std::string>();
  }
  const auto model = calib::model_from_string(model_name);
  if (!model) throw UsageError(file + ": model: unknown model '" + model_name + "'");
  if (!doc.contains("parameters") || !doc["parameters"].is_object())
    throw UsageError(file + ": parameters: missing");
  const auto& p = doc["parameters"];
  auto need = [&](const char* key) -> const json& {
    if (!p.contains(key)) throw UsageError(file + ": parameters." + key + ": missing");
    return p[key];
  };
  const auto A = read_mat(need("A"), file, "parameters.A");
  const auto B0 = read_vec(need("B0_nT"), file, "parameters.B0_nT");
  const std::string stored_model = doc.value("model", model_name);
  if (*model == calib::Model::affine) {
    if (stored_model != "affine")
      throw UsageError(file + ": model: an affine correction needs an affine calibration, not '" +
                       stored_model + "'");
    return calib::Calibration::affine(B0, A);
  }
  if (stored_model == "affine")
    throw UsageError(file + ": model: an affine calibration cannot be applied as '" + model_name +
                     "'");
  if (p.contains("b_ij_nT"))
    return calib::Calibration::from_b_ij(*model, B0,
                                         read_mat(p["b_ij_nT"], file, "parameters.b_ij_nT"), A);
  return calib::Calibration(*model, B0, read_vec(need("b_nT"), file, "parameters.b_nT"), A);
}

}  // namespace hb::bench
