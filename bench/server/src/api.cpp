#include "api.hpp"

#include "hb/report/certificates.hpp"

#include <algorithm>
#include <array>
#include <cctype>
#include <cmath>

#include "hb/app/report_files.hpp"
#include "hb/calib/types.hpp"
#include "hb/common/errors.hpp"
#include "hb/report/formats.hpp"
#include "hb/report/report.hpp"

namespace hb::server {

namespace {

using nlohmann::json;

json vec(const calib::Vec3& v) { return json::array({v[0], v[1], v[2]}); }
json opt(const std::optional<std::string>& s) { return s ? json(*s) : json(nullptr); }

std::string lower(std::string s) {
  std::transform(s.begin(), s.end(), s.begin(),
                 [](unsigned char c) { return static_cast<char>(std::tolower(c)); });
  return s;
}

// The verdict of a run: its primary model's latest validation (the recipe's model is fitted
// first), the decision under the recipe's rule. A completed, fitted run whose recipe
// validates nothing is "not_validated".
struct Verdict {
  std::optional<std::string> word;
  std::optional<std::string> model;
  std::optional<db::ValidationRecord> validation;
};

Verdict verdict_of(db::RunReader& store, const db::RunRecord& r) {
  Verdict v;
  if (r.status != common::RunStatus::completed) return v;
  const auto fits = store.fits(r.id);
  if (fits.empty()) return v;
  v.model = fits.front().model;
  v.validation = store.latest_validation(r.id, *v.model);
  v.word = v.validation ? v.validation->decision : "not_validated";
  return v;
}

json verdict_word(const Verdict& v) { return v.word ? json(*v.word) : json(nullptr); }

json passed_of(const Verdict& v) {
  return v.validation ? json(v.validation->decision == "pass") : json(nullptr);
}

json summary(db::RunReader& store, const db::RunRecord& r) {
  const Verdict v = verdict_of(store, r);
  const auto chain = report::certificate_chain(store, r.id);
  const auto certificate =
      chain.empty() ? std::nullopt : std::optional<report::CertificateState>(chain.back());
  return {{"id", r.id},
          {"serial", r.dut_serial},
          {"recipe", r.recipe_name},
          {"purpose", r.purpose},
          {"certificate", certificate ? json(certificate->number) : json(nullptr)},
          {"certificate_status",
           certificate ? json(report::to_string(certificate->status)) : json(nullptr)},
          {"status", common::to_string(r.status)},
          {"reason", opt(r.reason)},
          {"passed", passed_of(v)},
          {"verdict", verdict_word(v)},
          {"model", opt(v.model)},
          {"operator", r.operator_name},
          {"started_at", r.started_at},
          {"ended_at", opt(r.ended_at)}};
}

// One validation vector of the reported model, as its dwell's row of the step list shows it.
struct ValidatedVector {
  calib::Vec3 true_nT;
  double max_axis_error_nT;
  double limit_per_axis_nT;
  std::optional<analysis::Decision> decision;
  bool used = false;
};

json dwell_figures(db::RunReader& store, int64_t run_id, const db::StepRecord& s) {
  json j = {{"setpoint_nT", json::array({s.field_nT[0], s.field_nT[1], s.field_nT[2]})},
            {"samples_planned", s.samples_planned},
            {"samples_valid", s.n_valid},
            {"field_tolerance_nT", s.tolerance_nT},
            {"mean_nT", nullptr},
            {"noise_nT", nullptr},
            {"readback_error_nT", nullptr}};
  if (s.readback_end_nT) {
    double worst = 0.0;
    for (std::size_t i = 0; i < 3; ++i)
      worst = std::max(worst, std::abs((*s.readback_end_nT)[i] - s.field_nT[i]));
    j["readback_error_nT"] = worst;
  }
  if (s.status == db::StepStatus::pending) return j;
  // The mean and the sample standard deviation of the step's valid readings, per axis: the
  // field the sensor read and its noise (what a zero-field session is recorded for).
  std::array<double, 3> sum{}, sum2{};
  std::size_t n = 0;
  const auto samples = store.samples(run_id, s.idx);
  for (const auto& m : samples) {
    if (!m.valid) continue;
    ++n;
    for (std::size_t i = 0; i < 3; ++i) sum[i] += m.field_nT[i];
  }
  if (n == 0) return j;
  std::array<double, 3> mean{};
  for (std::size_t i = 0; i < 3; ++i) mean[i] = sum[i] / static_cast<double>(n);
  for (const auto& m : samples) {
    if (!m.valid) continue;
    for (std::size_t i = 0; i < 3; ++i)
      sum2[i] += (m.field_nT[i] - mean[i]) * (m.field_nT[i] - mean[i]);
  }
  j["mean_nT"] = json::array({mean[0], mean[1], mean[2]});
  if (n > 1) {
    json sd = json::array();
    for (std::size_t i = 0; i < 3; ++i)
      sd.push_back(std::sqrt(sum2[i] / static_cast<double>(n - 1)));
    j["noise_nT"] = sd;
  }
  return j;
}

// Every planned step of the run, in order, with its state and, for a dwell, what it measured
// against the limits it has: the coil's readback against the dwell's tolerance, and for a
// validation dwell the calibrated error against its limit once the fit has validated it.
json step_list(db::RunReader& store, int64_t run_id, const std::vector<db::StepRecord>& steps,
               std::vector<ValidatedVector> validated) {
  json out = json::array();
  for (const auto& s : steps) {
    json j = {{"index", s.idx},
              {"kind", s.kind},
              {"role", s.role},
              {"label", s.label},
              {"status", common::to_string(s.status)}};
    if (s.kind == "dwell") j.update(dwell_figures(store, run_id, s));
    if (s.role == "validation") {
      j["limit_per_axis_nT"] = s.limit_per_axis_nT ? json(*s.limit_per_axis_nT) : json(nullptr);
      j["max_axis_error_nT"] = nullptr;
      j["decision"] = nullptr;
      // The analysis validates the completed validation dwells in order, one vector each.
      for (auto& v : validated) {
        if (v.used || s.status != db::StepStatus::completed) continue;
        if ((v.true_nT - calib::to_vec3(s.field_nT)).cwiseAbs().maxCoeff() > 1e-6) continue;
        v.used = true;
        j["max_axis_error_nT"] = v.max_axis_error_nT;
        j["limit_per_axis_nT"] = v.limit_per_axis_nT;
        j["decision"] = v.decision ? json(analysis::to_string(*v.decision)) : json(nullptr);
        break;
      }
    }
    out.push_back(j);
  }
  return out;
}

}  // namespace

json run_list(db::RunReader& store, const std::optional<std::string>& serial,
              const std::optional<std::string>& search, std::size_t limit) {
  json out = json::array();
  const std::string needle = search ? lower(*search) : "";
  for (const auto& r : store.runs(serial)) {
    if (out.size() >= limit) break;
    if (search && lower(r.dut_serial).find(needle) == std::string::npos) continue;
    out.push_back(summary(store, r));
  }
  return out;
}

std::optional<json> run_detail(db::RunReader& store, int64_t run_id) {
  const auto r = store.run(run_id);
  if (!r) return std::nullopt;
  json j = summary(store, *r);
  j["uuid"] = r->uuid;
  j["instruments"] = {
      {"coil",
       {{"model", r->coil_model}, {"serial", r->coil_serial}, {"firmware", r->coil_firmware}}},
      {"magnetometer",
       {{"model", r->mag_model}, {"serial", r->mag_serial}, {"firmware", r->mag_firmware}}}};
  j["software_version"] = r->software_version;

  const auto steps = store.steps(run_id);
  std::size_t completed = 0;
  for (const auto& s : steps) completed += s.status == db::StepStatus::completed;
  j["steps"] = {{"planned", steps.size()}, {"completed", completed}};
  j["samples"] = {{"valid", store.count_samples(run_id, true)},
                  {"all", store.count_samples(run_id, false)}};

  json models = json::array();
  std::vector<std::string> seen;
  for (const auto& f : store.fits(run_id)) {
    if (std::find(seen.begin(), seen.end(), f.model) != seen.end()) continue;
    seen.push_back(f.model);
    json m = {{"model", f.model}, {"validation", nullptr}};
    if (const auto v = store.latest_validation(run_id, f.model))
      m["validation"] = {{"decision", v->decision},
                         {"decision_rule", v->decision_rule},
                         {"passed", v->passed},
                         {"limit_per_axis_nT", v->limit_per_axis_nT},
                         {"max_axis_error_nT", v->max_axis_error_nT},
                         {"mean_modulus_nT", v->mean_modulus_nT},
                         {"max_modulus_nT", v->max_modulus_nT}};
    models.push_back(m);
  }
  j["models"] = models;

  // The validation table of the reported model, as the report shows it.
  j["validation"] = nullptr;
  std::vector<ValidatedVector> validated;
  bool fitted = false;
  if (!seen.empty()) {
    try {
      const report::Report report = report::build_report(store, run_id, "");
      fitted = true;
      if (report.validation) {
        const auto& f = report.validation->figures;
        json vectors = json::array();
        for (const auto& x : report.validation->vectors) {
          validated.push_back(
              {x.true_nT, x.error_nT.cwiseAbs().maxCoeff(), x.limit_per_axis_nT, x.decision});
          vectors.push_back(
              {{"true_nT", vec(x.true_nT)},
               {"measured_nT", vec(x.measured_nT)},
               {"corrected_nT", vec(x.corrected_nT)},
               {"error_nT", vec(x.error_nT)},
               {"error_modulus_nT", x.error_modulus_nT},
               {"limit_per_axis_nT", x.limit_per_axis_nT},
               {"decision", x.decision ? json(analysis::to_string(*x.decision)) : json(nullptr)},
               {"passed", x.passed}});
        }
        j["validation"] = {{"model", report.model},
                           {"decision", analysis::to_string(f.decision)},
                           {"decision_rule", calib::to_string(f.rule)},
                           {"passed", f.passed},
                           {"limit_per_axis_nT", f.limit_per_axis_nT},
                           {"max_axis_error_nT", f.max_axis_error_nT},
                           {"mean_modulus_nT", f.mean_modulus_nT},
                           {"max_modulus_nT", f.max_modulus_nT},
                           {"vectors", vectors}};
      }
    } catch (const common::NotFoundError&) {
      // A fit that cannot be reported leaves the run without reports, nothing else.
    }
  }
  json reports = json::object();
  if (fitted) {
    const std::string base = "/api/runs/" + std::to_string(run_id) + "/report.";
    for (const auto& f : report::formats())
      reports[std::string(f.name)] = base + std::string(f.name);
  }
  j["reports"] = reports;

  j["step_list"] = step_list(store, run_id, steps, std::move(validated));

  json events = json::array();
  for (const auto& e : store.events(run_id))
    events.push_back({{"at", e.at}, {"kind", common::to_string(e.kind)}, {"message", e.message}});
  j["events"] = events;
  return j;
}

std::optional<RenderedReport> render_report(db::RunReader& store, int64_t run_id,
                                            const std::string& format) {
  report::Report report;
  try {
    report = report::build_report(store, run_id, "");
  } catch (const common::NotFoundError&) {
    return std::nullopt;
  }
  const auto* f = report::find_format(format);
  if (!f) return std::nullopt;
  const std::string base = app::report_file_base(report, ".");
  const std::string name =
      base.substr(base.find_last_of('/') + 1) + "." + std::string(f->extension);
  return RenderedReport{std::string(f->content_type), f->render(report), name};
}

}  // namespace hb::server
