// The report model, built from the store: the run, its latest fit of the model, the
// validation, the other models, the step statistics and the serial's history.
#include <map>

#include <fmt/format.h>

#include "hb/bench/analysis.hpp"
#include "hb/bench/errors.hpp"
#include "hb/bench/report.hpp"
#include "stored_json.hpp"

namespace hb::bench {

namespace {

ValidationFigures figures(const db::ValidationRecord& v) {
  return {v.limit_per_axis_nT, v.passed, v.max_axis_error_nT, v.mean_modulus_nT, v.max_modulus_nT};
}

RunInfo run_info(const db::RunRecord& r) {
  RunInfo info;
  info.id = r.id;
  info.uuid = r.uuid;
  info.recipe = r.recipe_name;
  info.recipe_sha256 = r.recipe_sha256;
  info.status = r.status;
  info.started = r.started_at;
  info.ended = r.ended_at;
  info.operator_name = r.operator_name;
  info.software_version = r.software_version;
  info.seed = r.seed;
  info.station = r.station;
  info.coil = {r.coil_model, r.coil_serial, r.coil_firmware};
  info.magnetometer = {r.mag_model, r.mag_serial, r.mag_firmware};
  if (!r.config_json.empty()) info.config = nlohmann::json::parse(r.config_json);
  return info;
}

}  // namespace

std::vector<StepPoint> completed_dwells(db::RunReader& store, int64_t run_id) {
  std::vector<StepPoint> out;
  for (const auto& d : recorded_dwells(store, run_id)) {
    const auto& st = d.observation.stats;
    StepPoint p;
    p.index = d.step.idx;
    p.role = d.step.role;
    p.applied_nT = d.observation.applied_nT;
    p.mean_nT = st.mean_nT;
    p.sem_nT = st.sem_nT;
    p.n = st.n;
    p.n_invalid = st.n_invalid;
    if (d.observation.session >= 0) p.session = d.observation.session;
    out.push_back(p);
  }
  return out;
}

Report build_report(db::RunReader& store, int64_t run_id, const std::string& model_in) {
  const auto run = store.run(run_id);
  if (!run) throw NotFoundError(fmt::format("run {}: no such run", run_id));
  const auto fits = store.fits(run_id);
  if (fits.empty())
    throw NotFoundError(
        fmt::format("run {} ({}): no calibration has been fitted for it", run_id, run->status));
  Report r;
  r.serial = run->dut_serial;
  r.model = model_in.empty() ? fits.front().model : model_in;
  const auto fit = store.latest_fit(run_id, r.model);
  if (!fit) throw NotFoundError(fmt::format("run {}: no fit of model '{}'", run_id, r.model));
  const std::string where = fmt::format("run {}'s fit {}", run_id, fit->id);
  r.parameters = FitSummary::from_json(nlohmann::json::parse(fit->parameters_json), where);
  r.fit_id = fit->id;
  r.fit_created_at = fit->created_at;
  r.fit_software_version = fit->software_version;
  r.run = run_info(*run);
  if (const auto v = store.latest_validation(run_id, r.model))
    r.validation = Validation{figures(*v), detail::validation_rows_from_json(
                                               nlohmann::json::parse(v->vectors_json), where)};
  // The run's other models, side by side (latest fit of each).
  std::map<std::string, bool> seen;
  for (const auto& f : fits) {
    if (seen[f.model]) continue;
    seen[f.model] = true;
    ModelComparison c{f.model, std::nullopt};
    if (const auto v = store.latest_validation(run_id, f.model)) c.validation = figures(*v);
    r.comparison.push_back(c);
  }
  r.steps = completed_dwells(store, run_id);
  // The serial's history: this model's latest fit of every completed run, oldest first.
  const auto runs = store.runs(run->dut_serial);
  for (auto it = runs.rbegin(); it != runs.rend(); ++it) {
    if (it->status != "completed") continue;
    const auto f = store.latest_fit(it->id, r.model);
    if (!f) continue;
    const auto p = FitSummary::from_json(nlohmann::json::parse(f->parameters_json),
                                         fmt::format("run {}'s fit {}", it->id, f->id));
    HistoryPoint h{it->id, it->started_at, it->station, p.B0_nT, p.b_nT, p.A, std::nullopt};
    if (const auto v = store.latest_validation(it->id, r.model)) h.passed = v->passed;
    r.history.push_back(h);
  }
  return r;
}

}  // namespace hb::bench
