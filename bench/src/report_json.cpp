// The calibration document: the report as JSON, loadable by `bench correct --calibration`.
#include "hb/bench/report.hpp"
#include "stored_json.hpp"

namespace hb::bench {

namespace {

constexpr const char* kDocumentFormat = "helmholtz-bench/calibration@1";

using detail::mat_json;
using detail::vec_json;
using nlohmann::json;

json figures_json(const ValidationFigures& v) {
  return {{"limit_per_axis_nT", v.limit_per_axis_nT},
          {"passed", v.passed},
          {"max_axis_error_nT", v.max_axis_error_nT},
          {"mean_modulus_nT", v.mean_modulus_nT},
          {"max_modulus_nT", v.max_modulus_nT}};
}

json identity_json(const InstrumentIdentity& i) {
  return {{"model", i.model}, {"serial", i.serial}, {"firmware", i.firmware}};
}

}  // namespace

json render_json(const Report& r) {
  json doc = r.parameters.to_json();
  doc["format"] = kDocumentFormat;
  doc["serial"] = r.serial;
  doc["model"] = r.model;
  doc["fit"]["id"] = r.fit_id;
  doc["fit"]["created_at"] = r.fit_created_at;
  doc["fit"]["software_version"] = r.fit_software_version;
  const RunInfo& run = r.run;
  doc["run"] = {
      {"id", run.id},
      {"uuid", run.uuid},
      {"recipe", run.recipe},
      {"recipe_sha256", run.recipe_sha256},
      {"status", run.status},
      {"started", run.started},
      {"ended", run.ended ? json(*run.ended) : json()},
      {"operator", run.operator_name},
      {"software_version", run.software_version},
      {"seed", run.seed ? json(*run.seed) : json()},
      {"station", run.station},
      {"instruments",
       {{"coil", identity_json(run.coil)}, {"magnetometer", identity_json(run.magnetometer)}}},
      {"config", run.config}};
  if (r.validation) {
    doc["validation"] = figures_json(r.validation->figures);
    doc["validation"]["vectors"] = detail::validation_rows_json(r.validation->vectors);
  }
  json comparison = json::array();
  for (const auto& c : r.comparison) {
    json row = {{"model", c.model}};
    if (c.validation) {
      row["passed"] = c.validation->passed;
      row["max_axis_error_nT"] = c.validation->max_axis_error_nT;
      row["mean_modulus_nT"] = c.validation->mean_modulus_nT;
      row["max_modulus_nT"] = c.validation->max_modulus_nT;
    }
    comparison.push_back(row);
  }
  doc["comparison"] = comparison;
  json steps = json::array();
  for (const auto& s : r.steps)
    steps.push_back({{"index", s.index},
                     {"role", s.role},
                     {"applied_nT", vec_json(s.applied_nT)},
                     {"mean_nT", vec_json(s.mean_nT)},
                     {"sem_nT", vec_json(s.sem_nT)},
                     {"n", s.n},
                     {"n_invalid", s.n_invalid},
                     {"session", s.session ? json(*s.session) : json()}});
  doc["steps"] = steps;
  json history = json::array();
  for (const auto& h : r.history) {
    json row = {{"run", h.run},
                {"started", h.started},
                {"station", h.station},
                {"B0_nT", vec_json(h.B0_nT)},
                {"b_nT", vec_json(h.b_nT)},
                {"A", mat_json(h.A)}};
    if (h.passed) row["passed"] = *h.passed;
    history.push_back(row);
  }
  doc["history"] = history;
  return doc;
}

}  // namespace hb::bench
