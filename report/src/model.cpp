// The report model, built from the store: the run, its latest fit of the model, the
// validation, the other models, the step statistics and the serial's history.
#include <algorithm>
#include <chrono>
#include <cmath>
#include <limits>
#include <map>

#include <fmt/format.h>

#include "hb/analysis/analyse.hpp"
#include "hb/analysis/correct.hpp"
#include "hb/analysis/document_json.hpp"
#include "hb/calib/uncertainty.hpp"
#include "hb/common/dates.hpp"
#include "hb/common/errors.hpp"
#include "hb/instruments/simulator_identity.hpp"
#include "hb/report/certificates.hpp"
#include "hb/report/control_charts.hpp"
#include "hb/report/report.hpp"

namespace hb::report {

namespace {

// A stored validation with its rule and decision. Each vector's decision is taken again under
// the validation's rule, so the rows always agree with the decision they add up to, also in a
// validation stored before rules were named (which was simple acceptance).
analysis::Validation validation_of(const db::ValidationRecord& v, const std::string& where) {
  const auto rule = calib::decision_rule_from_string(v.decision_rule);
  const auto decision = analysis::decision_from_string(v.decision);
  if (!rule || !decision)
    throw common::InputError(
        fmt::format("{}: validation {} has decision '{}' under rule '{}', "
                    "which this version does not know",
                    where, v.id, v.decision, v.decision_rule));
  analysis::Validation out;
  out.figures = {v.limit_per_axis_nT, *rule,
                 *decision,           *decision == analysis::Decision::pass,
                 v.max_axis_error_nT, v.mean_modulus_nT,
                 v.max_modulus_nT};
  out.vectors =
      analysis::stored::validation_rows_from_json(nlohmann::json::parse(v.vectors_json), where);
  for (auto& row : out.vectors) {
    row.decision = analysis::decide(*rule, row.error_nT, row.U_nT, row.limit_per_axis_nT);
    row.passed = row.decision == analysis::Decision::pass;
  }
  return out;
}

// The station of the run's stored configuration, which is what the run was made on.
analysis::StationProfile stored_station(const db::RunRecord& r) {
  if (r.config_json.empty()) return {};
  const std::string where = fmt::format("run {}'s stored configuration", r.id);
  const common::Json config = common::parse_json(r.config_json, where);
  const common::JsonReader j(config, where);
  if (!j.is_object() || !j.has("station")) return {};
  return analysis::station_from_json(j.at("station"));
}

std::string date_of(const std::string& iso) {
  return iso.substr(0, std::min<std::size_t>(10, iso.size()));
}

std::string add_days(const std::string& date, int days) {
  const auto day = common::iso_day(date);
  return day ? common::iso_date(*day + std::chrono::days{days}) : "";
}

template <class T>
T in_units(const T& delta, const T& u_prev, const T& u) {
  const T combined = (u_prev.array().square() + u.array().square()).sqrt().matrix();
  return delta.binaryExpr(combined, [](double d, double c) {
    return c > 0.0 ? d / c : std::numeric_limits<double>::quiet_NaN();
  });
}

}  // namespace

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
  info.purpose = r.purpose;
  info.customer = r.customer;
  return info;
}

bool simulated_run(const RunInfo& run) {
  // The in-process bench is chosen by the URI "sim"; the simulator behind the real protocols
  // (`bench sim`) is reached by ordinary URIs but answers with its own identities.
  auto uri_is_sim = [&](const char* key) {
    const auto it = run.config.find(key);
    return it != run.config.end() && it->is_string() && it->get<std::string>() == "sim";
  };
  return uri_is_sim("coil") || uri_is_sim("magnetometer") ||
         run.magnetometer.firmware == instruments::kSimulatedSensorFirmware ||
         run.coil.serial == instruments::kSimulatedCoilSerial;
}

std::string environment_text(const Report& r) {
  return r.ambient_temperature_C ? r.ambient_temperature_recorded
                                 : "ambient temperature not recorded";
}

std::vector<StepPoint> completed_dwells(db::RunReader& store, int64_t run_id) {
  return completed_dwells(analysis::recorded_dwells(store, run_id));
}

std::vector<StepPoint> completed_dwells(const std::vector<analysis::RecordedDwell>& dwells) {
  std::vector<StepPoint> out;
  out.reserve(dwells.size());
  for (const auto& d : dwells) {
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
    if (d.observation.power_session >= 0) p.power_session = d.observation.power_session;
    out.push_back(p);
  }
  return out;
}

namespace {

// What `bench correct --with-uncertainty` gives one reading of each of `fields_nT`
// (corrected), from the same document and the same functions; none for a fit without an
// uncertainty budget.
std::vector<ReadingUncertainty> reading_uncertainties(const Report& r,
                                                      const std::vector<Vec3>& fields_nT) {
  nlohmann::json doc = r.parameters.to_json();
  doc["model"] = r.model;
  analysis::CorrectionBudget budget;
  try {
    budget = analysis::correction_budget_from_document(doc, "the report's fit");
  } catch (const common::InputError&) {
    return {};
  }
  const calib::Calibration cal = analysis::calibration_from_document(doc, "the report's fit", "");
  std::vector<ReadingUncertainty> out;
  for (const Vec3& field : fields_nT) {
    const auto figures =
        calib::correction_uncertainty(cal, budget.components, cal.forward(field), budget.reading);
    ReadingUncertainty u;
    u.field_nT = field;
    Vec3 U;
    bool determined = true;
    for (int c = 0; c < 3; ++c) {
      const auto& f = figures[static_cast<std::size_t>(c)];
      determined = determined && f.determined();
      U[c] = f.U;
    }
    if (determined) u.U_nT = U;
    out.push_back(u);
  }
  return out;
}

// The certificate a report states: `number`, else the run's current one.
std::optional<CertificateState> chosen_certificate(db::RunReader& store, int64_t run_id,
                                                   const std::optional<std::string>& number) {
  const auto chain = certificate_chain(store, run_id);
  if (!number) return chain.empty() ? std::nullopt : std::optional(chain.back());
  for (const auto& c : chain)
    if (c.number == *number) return c;
  throw common::NotFoundError(fmt::format("run {} has no certificate {}", run_id, *number));
}

CertificateInfo certificate_info(const CertificateState& c, const db::RunRecord& run,
                                 const analysis::StationProfile& station) {
  CertificateInfo info;
  info.number = c.number;
  info.issued_at = c.issued_at;
  info.calibration_date = date_of(run.ended_at.value_or(run.started_at));
  if (station.recalibration_interval_days)
    info.recalibration_date = add_days(info.calibration_date, *station.recalibration_interval_days);
  info.status = to_string(c.status);
  info.approved_by = c.approved_by;
  info.amends = c.amends;
  info.amend_reason = c.amend_reason;
  info.superseded_by = c.superseded_by;
  info.amendment = c.amendment;
  return info;
}

// `dwells`: the run's completed dwells when the caller has read them, else read here.
// `number`: the certificate to state, else the run's current one.
Report build(db::RunReader& store, int64_t run_id, const std::string& model_in,
             const std::vector<analysis::RecordedDwell>* dwells,
             const std::optional<std::string>& number = std::nullopt) {
  const auto run = store.run(run_id);
  if (!run) throw common::NotFoundError(fmt::format("run {}: no such run", run_id));
  const auto certificate = chosen_certificate(store, run_id, number);
  // An issued certificate states the analysis it was issued on, whatever was fitted after.
  const std::optional<int64_t> pin = certificate ? certificate->fit_id : std::nullopt;
  std::vector<db::FitRecord> fits = store.fits(run_id);
  std::erase_if(fits, [&](const db::FitRecord& f) { return pin && f.id > *pin; });
  if (fits.empty())
    throw common::NotFoundError(fmt::format("run {} ({}): no calibration has been fitted for it",
                                            run_id, common::to_string(run->status)));
  std::vector<db::ValidationRecord> validations;
  if (pin) {
    validations = store.validations(run_id);
    std::erase_if(validations, [&](const db::ValidationRecord& v) { return v.fit_id > *pin; });
  }
  auto latest_fit = [&](const std::string& model) -> std::optional<db::FitRecord> {
    if (!pin) return store.latest_fit(run_id, model);
    for (auto it = fits.rbegin(); it != fits.rend(); ++it)
      if (it->model == model) return *it;
    return std::nullopt;
  };
  auto latest_validation = [&](const std::string& model) -> std::optional<db::ValidationRecord> {
    if (!pin) return store.latest_validation(run_id, model);
    for (auto it = validations.rbegin(); it != validations.rend(); ++it)
      if (it->model == model) return *it;
    return std::nullopt;
  };
  Report r;
  r.serial = run->dut_serial;
  r.model = model_in.empty() ? fits.front().model : model_in;
  const auto fit = latest_fit(r.model);
  if (!fit)
    throw common::NotFoundError(fmt::format("run {}: no fit of model '{}'", run_id, r.model));
  const std::string where = fmt::format("run {}'s fit {}", run_id, fit->id);
  r.parameters =
      analysis::FitSummary::from_json(nlohmann::json::parse(fit->parameters_json), where);
  r.fit_id = fit->id;
  r.fit_created_at = fit->created_at;
  r.fit_software_version = fit->software_version;
  r.run = run_info(*run);
  if (const auto v = latest_validation(r.model)) r.validation = validation_of(*v, where);
  // The run's other models, side by side (latest fit of each).
  std::map<std::string, bool> seen;
  for (const auto& f : fits) {
    if (seen[f.model]) continue;
    seen[f.model] = true;
    ModelComparison c{f.model, std::nullopt, std::nullopt, std::nullopt, false};
    const auto latest = latest_fit(f.model);
    const auto stored =
        analysis::FitSummary::from_json(nlohmann::json::parse(latest->parameters_json),
                                        fmt::format("run {}'s fit {}", run_id, latest->id));
    c.loo_cv_rms_nT = stored.loo_cv_rms_nT;
    if (const auto v = latest_validation(f.model)) {
      const analysis::Validation stored_validation = validation_of(*v, where);
      c.validation = stored_validation.figures;
      c.validation_rms_nT =
          std::sqrt(analysis::rms_error_nT(stored_validation).squaredNorm() / 3.0);
    }
    r.comparison.push_back(c);
  }
  // The recommendation: the smallest leave-one-out error, what a model predicts for steps it
  // did not see. The validation error is shown beside it but does not rank: on a few vectors
  // a model with more parameters can win by chance. A model without a leave-one-out figure
  // ranks by its validation. The report's own model (the recipe's) stays recommended unless
  // another predicts clearly better, by more than kClearlyBetter: on sweeps of one sign the
  // affine model's offset absorbs b and it ties the paper's model, which it is not for fields
  // of the other sign.
  constexpr double kClearlyBetter = 0.9;
  auto score = [](const ModelComparison& c) {
    return c.loo_cv_rms_nT ? *c.loo_cv_rms_nT : c.validation_rms_nT.value_or(HUGE_VAL);
  };
  if (!r.comparison.empty()) {
    auto best = std::min_element(r.comparison.begin(), r.comparison.end(),
                                 [&](const auto& a, const auto& b) { return score(a) < score(b); });
    const auto own = std::find_if(r.comparison.begin(), r.comparison.end(),
                                  [&](const auto& c) { return c.model == r.model; });
    if (own != r.comparison.end() && score(*best) >= kClearlyBetter * score(*own)) best = own;
    best->recommended = true;
  }
  r.steps = dwells ? completed_dwells(*dwells) : completed_dwells(store, run_id);
  // The serial's history: this model's latest fit of its newest completed calibrations,
  // oldest first, each with its drift from the one before in units of U.
  const auto records = store.history(run->dut_serial, r.model, kHistoryLength);
  for (auto it = records.rbegin(); it != records.rend(); ++it) {
    const auto p = analysis::FitSummary::from_json(nlohmann::json::parse(it->parameters_json),
                                                   fmt::format("run {}'s fit", it->run_id));
    HistoryPoint h{it->run_id,
                   it->started_at,
                   it->station,
                   p.B0_nT,
                   p.b_nT,
                   p.A,
                   it->decision ? analysis::decision_from_string(*it->decision) : std::nullopt,
                   it->certificate,
                   analysis::expanded_or_2sigma(p),
                   std::nullopt};
    if (!r.history.empty()) {
      const HistoryPoint& prev = r.history.back();
      analysis::ParameterFigures d;
      d.B0_nT = in_units<Vec3>(h.B0_nT - prev.B0_nT, prev.U.B0_nT, h.U.B0_nT);
      d.b_nT = in_units<Vec3>(h.b_nT - prev.b_nT, prev.U.b_nT, h.U.b_nT);
      d.A = in_units<Mat3>(h.A - prev.A, prev.U.A, h.U.A);
      h.drift_in_U = d;
    }
    r.history.push_back(h);
  }
  r.station = stored_station(*run);
  // The last temperature the run recorded (a resumed run may have been asked again).
  for (const auto& e : store.events(run_id)) {
    if (e.kind != common::EventKind::environment) continue;
    if (e.value) {
      r.ambient_temperature_C = e.value;
      r.ambient_temperature_recorded = e.message;
    }
  }
  if (certificate) {
    r.certificate = certificate_info(*certificate, *run, r.station);
    // Only where the lab says so, and only when the history proposes one.
    if (r.station.recalibration_from_history) {
      const auto p = history_interval(store, run->dut_serial, run_id);
      if (p.days)
        r.certificate->recalibration_date =
            add_days(r.certificate->calibration_date, static_cast<int>(std::floor(*p.days)));
    }
  }
  r.simulated = simulated_run(r.run);
  std::vector<Vec3> fields{Vec3::Zero()};
  if (r.validation && !r.validation->vectors.empty())
    fields.push_back(std::max_element(r.validation->vectors.begin(), r.validation->vectors.end(),
                                      [](const auto& a, const auto& b) {
                                        return a.true_nT.norm() < b.true_nT.norm();
                                      })
                         ->true_nT);
  r.reading_uncertainty = reading_uncertainties(r, fields);
  return r;
}

}  // namespace

Report build_report(db::RunReader& store, int64_t run_id, const std::string& model) {
  return build(store, run_id, model, nullptr);
}

Report build_certificate_report(db::RunReader& store, int64_t run_id, const std::string& number) {
  return build(store, run_id, "", nullptr, number);
}

Report build_report(db::RunReader& store, int64_t run_id, const std::string& model,
                    const std::vector<analysis::RecordedDwell>& dwells) {
  return build(store, run_id, model, &dwells);
}

}  // namespace hb::report
