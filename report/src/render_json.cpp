// The calibration document: the report as JSON, loadable by `bench correct --calibration`.
#include <fmt/format.h>

#include "hb/analysis/document_json.hpp"
#include "hb/report/report.hpp"
#include "hb/report/verdict.hpp"

namespace hb::report {

namespace {

constexpr const char* kDocumentFormat = "helmholtz-bench/calibration@1";

using analysis::stored::mat_json;
using analysis::stored::vec_json;
using nlohmann::json;

json figures_json(const analysis::ValidationFigures& v) {
  return {
      {"limit_per_axis_nT", v.limit_per_axis_nT},    {"decision_rule", calib::to_string(v.rule)},
      {"decision", analysis::to_string(v.decision)}, {"passed", v.passed},
      {"max_axis_error_nT", v.max_axis_error_nT},    {"mean_modulus_nT", v.mean_modulus_nT},
      {"max_modulus_nT", v.max_modulus_nT}};
}

json identity_json(const InstrumentIdentity& i) {
  return {{"model", i.model}, {"serial", i.serial}, {"firmware", i.firmware}};
}

}  // namespace

std::string conformity_statement(const Report& r) {
  if (!r.validation) return "No validation was measured: no statement of conformity is made.";
  const auto& v = *r.validation;
  const std::string limit = fmt::format("{:g} nT per axis", v.figures.limit_per_axis_nT);
  std::size_t within = 0;  // vectors whose decision the uncertainty leaves open
  for (const auto& x : v.vectors)
    within += x.decision == analysis::Decision::conditional_pass ||
              x.decision == analysis::Decision::conditional_fail;
  const std::string open =
      fmt::format("{} of {} vectors lie within their expanded uncertainty of the limit", within,
                  v.vectors.size());
  const std::string word(verdict_word(decision_verdict(v.figures.decision)));
  switch (v.figures.decision) {
    case analysis::Decision::pass:
      return v.figures.rule == calib::DecisionRule::simple
                 ? "The corrected field is within the limit of " + limit +
                       " at every validation vector: " + word + "."
                 : "The corrected field conforms to the limit of " + limit +
                       " at every validation vector, its expanded uncertainty included: " + word +
                       ".";
    case analysis::Decision::conditional_pass:
      return "The corrected field is within the limit of " + limit + ", but " + open +
             ", so conformity is not shown with 95 % confidence: " + word + ".";
    case analysis::Decision::conditional_fail:
      return "The corrected field exceeds the limit of " + limit + " by less than its " +
             "expanded uncertainty (" + open + "): " + word + ".";
    case analysis::Decision::fail:
      break;
  }
  return v.figures.rule == calib::DecisionRule::guarded
             ? "Conformity with the limit of " + limit +
                   " is not shown once the expanded uncertainty is applied as a guard band: " +
                   word + "."
             : "The corrected field does not conform to the limit of " + limit + ": " + word + ".";
}

std::string decision_rule_text(const Report& r) {
  if (!r.validation) return "";
  return "Decision rule: " + analysis::describe(r.validation->figures.rule) +
         ". The decision above is the run's verdict everywhere, its exit status included.";
}

namespace {

json certificate_json(const Report& r) {
  const CertificateInfo& c = *r.certificate;
  const analysis::StationProfile& st = r.station;
  json env = json::object();
  if (r.ambient_temperature_C) {
    env["ambient_temperature_C"] = *r.ambient_temperature_C;
    env["recorded"] = r.ambient_temperature_recorded;
  }
  json reference = {{"description", st.reference.description},
                    {"coil_controller", identity_json(r.run.coil)},
                    {"certificate", st.reference.certificate},
                    {"calibrated", st.reference.calibrated},
                    {"due", st.reference.due}};
  // A supply cage's chain: the coil-system calibration, and the reference it was made with.
  if (st.coil_calibration) reference["coil_calibration"] = *st.coil_calibration;
  if (st.reference_magnetometer)
    reference["reference_magnetometer_certificate"] = st.reference_magnetometer->certificate;
  return {
      {"number", c.number},
      {"simulated", r.simulated},
      {"issued", c.draft() ? json(nullptr) : json(c.issued_at)},
      {"status", c.status},
      {"approved_by", c.approved_by.empty() ? json(nullptr) : json(c.approved_by)},
      {"approved_at", c.approved_by.empty() ? json(nullptr) : json(c.issued_at)},
      {"amends", c.amends ? json(*c.amends) : json(nullptr)},
      {"amendment_reason", c.amends ? json(c.amend_reason) : json(nullptr)},
      {"superseded_by", c.superseded_by ? json(*c.superseded_by) : json(nullptr)},
      {"calibration_date", c.calibration_date},
      {"recalibration_date", c.recalibration_date.empty() ? nlohmann::json(nullptr)
                                                          : nlohmann::json(c.recalibration_date)},
      {"laboratory",
       {{"name", st.lab.name},
        {"address", st.lab.address},
        {"accreditation_id", st.lab.accreditation_id}}},
      {"station", {{"id", st.id}, {"name", st.name}}},
      {"customer", r.run.customer},
      {"item",
       {{"model", r.run.magnetometer.model},
        {"serial", r.serial},
        {"firmware", r.run.magnetometer.firmware}}},
      {"operator", r.run.operator_name},
      {"method",
       {{"reference", kMethodReference},
        {"recipe", r.run.recipe},
        {"recipe_sha256", r.run.recipe_sha256},
        {"software", r.run.software_version}}},
      {"reference_standard", reference},
      {"environment", env},
      {"decision_rule", decision_rule_text(r)},
      {"conformity", conformity_statement(r)}};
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
      {"status", common::to_string(run.status)},
      {"started", run.started},
      {"ended", run.ended ? json(*run.ended) : json()},
      {"operator", run.operator_name},
      {"software_version", run.software_version},
      {"seed", run.seed ? json(*run.seed) : json()},
      {"station", run.station},
      {"instruments",
       {{"coil", identity_json(run.coil)}, {"magnetometer", identity_json(run.magnetometer)}}},
      {"config", run.config},
      {"purpose", run.purpose},
      {"customer", run.customer},
      {"simulated", r.simulated}};
  if (r.certificate) doc["certificate"] = certificate_json(r);
  if (r.validation) {
    doc["validation"] = figures_json(r.validation->figures);
    doc["validation"]["vectors"] = analysis::stored::validation_rows_json(r.validation->vectors);
    doc["validation"]["rms_error_nT"] = vec_json(analysis::rms_error_nT(*r.validation));
    doc["validation"]["decision_rule_text"] = analysis::describe(r.validation->figures.rule);
    const std::string kind = analysis::overall_kind(*r.validation);
    doc["validation"]["kind"] = kind.empty() ? json() : json(kind);
  }
  json comparison = json::array();
  for (const auto& c : r.comparison) {
    json row = {{"model", c.model}};
    if (c.validation) {
      row["decision"] = analysis::to_string(c.validation->decision);
      row["passed"] = c.validation->passed;
      row["max_axis_error_nT"] = c.validation->max_axis_error_nT;
      row["mean_modulus_nT"] = c.validation->mean_modulus_nT;
      row["max_modulus_nT"] = c.validation->max_modulus_nT;
    }
    row["loo_cv_rms_nT"] = c.loo_cv_rms_nT ? json(*c.loo_cv_rms_nT) : json();
    row["validation_rms_nT"] = c.validation_rms_nT ? json(*c.validation_rms_nT) : json();
    row["recommended"] = c.recommended;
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
    if (h.decision) {
      row["decision"] = analysis::to_string(*h.decision);
      row["passed"] = *h.decision == analysis::Decision::pass;
    }
    if (h.certificate) row["certificate"] = *h.certificate;
    row["U"] = analysis::stored::figures_json(h.U);
    if (h.drift_in_U) row["drift_in_U"] = analysis::stored::figures_json(*h.drift_in_U);
    history.push_back(row);
  }
  doc["history"] = history;
  return doc;
}

}  // namespace hb::report
