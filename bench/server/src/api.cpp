#include "api.hpp"

#include <algorithm>
#include <cctype>

#include "hb/app/report_files.hpp"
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
  return {{"id", r.id},
          {"serial", r.dut_serial},
          {"recipe", r.recipe_name},
          {"status", common::to_string(r.status)},
          {"reason", opt(r.reason)},
          {"passed", passed_of(v)},
          {"verdict", verdict_word(v)},
          {"model", opt(v.model)},
          {"operator", r.operator_name},
          {"started_at", r.started_at},
          {"ended_at", opt(r.ended_at)}};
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
  bool fitted = false;
  if (!seen.empty()) {
    try {
      const report::Report report = report::build_report(store, run_id, "");
      fitted = true;
      if (report.validation) {
        const auto& f = report.validation->figures;
        json vectors = json::array();
        for (const auto& x : report.validation->vectors)
          vectors.push_back(
              {{"true_nT", vec(x.true_nT)},
               {"measured_nT", vec(x.measured_nT)},
               {"corrected_nT", vec(x.corrected_nT)},
               {"error_nT", vec(x.error_nT)},
               {"error_modulus_nT", x.error_modulus_nT},
               {"limit_per_axis_nT", x.limit_per_axis_nT},
               {"decision", x.decision ? json(analysis::to_string(*x.decision)) : json(nullptr)},
               {"passed", x.passed}});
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
