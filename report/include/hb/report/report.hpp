#pragma once
// The report of one calibration (a run's latest fit of one model), as typed data built once
// from the store; every output format renders this model, none reads another's output.
#include <cstdint>
#include <optional>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "hb/analysis/document.hpp"
#include "hb/analysis/station_profile.hpp"
#include "hb/db/reader.hpp"

namespace hb::analysis {
struct RecordedDwell;
}

namespace hb::report {

using analysis::Decomposition;
using analysis::Diagnostic;
using analysis::FitSummary;
using analysis::Mat3;
using analysis::ParameterFigures;
using analysis::Validation;
using analysis::ValidationFigures;
using analysis::ValidationRow;
using analysis::Vec3;

// The method every calibration follows, as a certificate cites it.
inline constexpr const char* kMethodReference =
    "Hao Dong, Sheng Tao, Chen Xiaoqian: The error correction of three-axis magnetometer "
    "measurement. Spacecraft Environment Engineering 28(5), 2011, pp. 463-466, "
    "doi:10.3969/j.issn.1673-1379.2011.05.012";

// The run's other models beside the reported one.
struct ModelComparison {
  std::string model;
  std::optional<analysis::ValidationFigures> validation;
  std::optional<double> loo_cv_rms_nT;
  std::optional<double> validation_rms_nT;  // per-axis RMS error over the vectors
  bool recommended = false;
};

// A completed dwell's statistics: the points of the plots.
struct StepPoint {
  int index = 0;
  std::string role;
  Vec3 applied_nT = Vec3::Zero();
  Vec3 mean_nT = Vec3::Zero();
  Vec3 sem_nT = Vec3::Zero();
  std::size_t n = 0;
  std::size_t n_invalid = 0;
  std::optional<int> session;
  // The power session the dwell ran in: the session-referenced estimator measures a sweep
  // dwell from the zero-field mean of this session.
  std::optional<int> power_session;
};

// One earlier (or this) calibration of the same serial and model.
struct HistoryPoint {
  int64_t run = 0;
  std::string started;
  std::string station;  // the bench it was calibrated on
  Vec3 B0_nT = Vec3::Zero();
  Vec3 b_nT = Vec3::Zero();
  Mat3 A = Mat3::Identity();
  std::optional<analysis::Decision> decision;  // none when it was not validated
  std::optional<std::string> certificate;
  // The expanded uncertainty of this calibration's parameters, where it has one, or twice
  // its 1σ.
  analysis::ParameterFigures U;
  // The change from the previous calibration in units of the uncertainty of that change,
  // √(U_prev² + U²); absent for the first.
  std::optional<analysis::ParameterFigures> drift_in_U;
};

// The certificate of a completed calibration (its number is stored and never reused).
struct CertificateInfo {
  std::string number;
  std::string issued_at;         // ISO 8601 time of the issue; empty for a draft
  std::string calibration_date;  // YYYY-MM-DD: the day the run ended
  // YYYY-MM-DD, the station's interval after the calibration; empty when the station states
  // no interval.
  std::string recalibration_date;
  // Its life (certificates.hpp): "draft", "issued" or "superseded"; who approved it; the
  // number it replaces and why; the number that replaced it.
  std::string status = "issued";
  std::string approved_by;
  std::optional<std::string> amends;
  std::string amend_reason;
  std::optional<std::string> superseded_by;
  int amendment = 0;  // 0 for the run's first certificate, then 1, 2, … for its amendments
  bool draft() const { return status == "draft"; }
};

struct InstrumentIdentity {
  std::string model, serial, firmware;
};

struct RunInfo {
  int64_t id = 0;
  std::string uuid;
  std::string recipe;
  std::string recipe_sha256;
  common::RunStatus status = common::RunStatus::running;
  std::string started;
  std::optional<std::string> ended;
  std::string operator_name;
  std::string software_version;
  std::optional<std::uint64_t> seed;
  // The bench the run was recorded on: its station id (docs/fleet.md).
  std::string station;
  InstrumentIdentity coil, magnetometer;
  nlohmann::json config = nlohmann::json::object();
  std::string purpose;   // calibration | check
  std::string customer;  // may be empty
};

// The expanded uncertainty (95 %) `bench correct --with-uncertainty` gives one reading, at
// a field of the run: the certificate's example of what a user of it meets.
struct ReadingUncertainty {
  Vec3 field_nT = Vec3::Zero();  // the corrected field the reading stands for
  std::optional<Vec3> U_nT;      // none: not determined on some axis
};

struct Report {
  std::string serial;
  std::string model;
  analysis::FitSummary parameters;
  int64_t fit_id = 0;
  std::string fit_created_at;
  std::string fit_software_version;
  RunInfo run;
  std::optional<analysis::Validation> validation;
  std::vector<ModelComparison> comparison;
  std::vector<StepPoint> steps;
  std::vector<HistoryPoint> history;  // oldest first, at most kHistoryLength
  // The laboratory and reference standard, from the run's stored configuration.
  analysis::StationProfile station;
  std::optional<CertificateInfo> certificate;
  // The conditions of the calibration the run recorded: the ambient temperature, when a
  // prompt of its recipe asked for it, and that prompt's log entry (who gave it, when).
  std::optional<double> ambient_temperature_C;
  std::string ambient_temperature_recorded;
  // Made on the simulated bench (simulated_run()): every format says so on every page.
  bool simulated = false;
  // U of one corrected reading at zero field and at the run's largest validation field;
  // empty when the fit has no uncertainty budget.
  std::vector<ReadingUncertainty> reading_uncertainty;
};

// Whether a run was made on the simulated bench rather than on instruments: the one place
// that decides it, from what the store records of the run (its configuration's instrument
// URIs, the identities the instruments gave).
bool simulated_run(const RunInfo& run);
// What a report holds of a stored run.
RunInfo run_info(const db::RunRecord& r);

// "22.5 °C (answered by A. Tech at …)" or "ambient temperature not recorded".
std::string environment_text(const Report& r);

// How many calibrations a report's history shows (the newest): a fixed length, so a report
// costs the same however many runs a serial has.
inline constexpr std::size_t kHistoryLength = 20;

// The report of the latest fit of `model` of a run (its primary model when empty).
// NotFoundError for an unknown run or an absent fit.
Report build_report(db::RunReader& store, int64_t run_id, const std::string& model);
// The report of the run as one of its certificates (a number of certificate_chain()) states
// it: the analysis it certifies and that certificate's status. NotFoundError for a number the
// run was never given.
Report build_certificate_report(db::RunReader& store, int64_t run_id, const std::string& number);
// The same from the run's completed dwells as analysis::recorded_dwells() read them (the
// analysis of a run that is then reported reads every sample once, not twice).
Report build_report(db::RunReader& store, int64_t run_id, const std::string& model,
                    const std::vector<analysis::RecordedDwell>& dwells);
// The completed dwells of a run with their statistics over the valid samples.
std::vector<StepPoint> completed_dwells(db::RunReader& store, int64_t run_id);
std::vector<StepPoint> completed_dwells(const std::vector<analysis::RecordedDwell>& dwells);

// The calibration document (`bench report --format json`, the input of `bench correct`).
nlohmann::json render_json(const Report& r);
// The Table-1 layout as plain text, for the terminal after a run: no line wider than `width`
// columns (tables go on in blocks below, paragraphs wrap).
std::string render_text(const Report& r, std::size_t width = 80);
// For a person, Markdown; every string from the run is escaped.
std::string render_markdown(const Report& r);
// Self-contained HTML with inline SVG plots; every string from the run is escaped.
std::string render_html(const Report& r);
// A4 PDF: the certificate of a completed calibration, or the report of any other run.
std::string render_pdf(const Report& r);

// The certificate's statement of conformity under its decision rule, and that rule, in words.
std::string conformity_statement(const Report& r);
std::string decision_rule_text(const Report& r);

// Text from a run (serials, operator names, recipe names) is data, never markup: HTML
// entities for <>&"'. Every report passes such strings through this.
std::string html_escape(const std::string& s);

}  // namespace hb::report
