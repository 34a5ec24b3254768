#pragma once
// The report of one calibration (a run's latest fit of one model), as typed data built once
// from the store; every output format renders this model, none reads another's output.
#include <cstdint>
#include <optional>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "hb/bench/station.hpp"
#include "hb/calib/noise.hpp"
#include "hb/calib/types.hpp"
#include "hb/db/store.hpp"

namespace hb::bench {

using calib::Mat3;
using calib::Vec3;

// A as a metrologist reads it: per-axis scale factors, the non-orthogonality of the sensor's
// axes and their misalignment to the coil frame (docs/calibration.md gives the convention
// that composes A from them).
struct Decomposition {
  Vec3 scale = Vec3::Ones();
  Vec3 non_orthogonality_deg = Vec3::Zero();
  Vec3 misalignment_deg = Vec3::Zero();
};

// Numbers in the shape of the parameters: their uncertainties, coverage factors or degrees
// of freedom, key for key.
struct ParameterFigures {
  Vec3 B0_nT = Vec3::Zero();
  Vec3 b_nT = Vec3::Zero();
  Mat3 b_ij_nT = Mat3::Zero();
  Mat3 A = Mat3::Zero();
  std::optional<Decomposition> decomposition;
};

// Something the analysis found that a reader must know: saturation, a single zero-field
// session, lack of fit, hysteresis, ...
struct Diagnostic {
  std::string code;  // saturation | single_session | lack_of_fit | hysteresis | ...
  std::string message;
  std::optional<int> step;  // the plan index it concerns, if one
};

// One family of sources of the uncertainty budget ("line fits", "zero-field sessions",
// "coil constant", ...): its covariance over the 21 parameters (calib/uncertainty.hpp's order)
// and its degrees of freedom (the smallest of the family's; none: infinite, Type B).
struct BudgetSource {
  std::string source;
  std::string type;  // "A" | "B"
  std::optional<double> dof;
  Eigen::Matrix<double, 21, 21> covariance = Eigen::Matrix<double, 21, 21>::Zero();
  std::vector<int> undetermined;  // parameters it bears on but cannot evaluate
};

// The sensor's power-up repeatability (σ of the offset each power-up draws): what every
// corrected reading carries after a fresh power-up, whatever the calibration.
struct Repeatability {
  std::optional<Vec3> sd_nT;  // none: not determined
  std::optional<double> dof;  // none: infinite (the station's figure)
  std::string source;         // "zero-field sessions" | "station" | "not determined"
};

struct NoiseFigures {
  Vec3 sample_sd_nT = Vec3::Zero();  // within-dwell sd pooled over the dwells used
  double dof = 0.0;
  // From the zero-field sessions' readings: white level, Allan deviation, drift (none in a
  // document of an older bench, or without zero-field sessions).
  std::optional<calib::NoiseCharacter> character;
};

// What the analysis stores for each fit (the fits table's parameters_json), and reads back.
struct FitSummary {
  Vec3 B0_nT = Vec3::Zero();  // the offset o for an affine fit
  Vec3 b_nT = Vec3::Zero();
  std::optional<Mat3> b_ij_nT;
  Mat3 A = Mat3::Identity();
  // 1σ
  Vec3 B0_sigma_nT = Vec3::Zero();
  Vec3 b_sigma_nT = Vec3::Zero();
  Mat3 b_ij_sigma_nT = Mat3::Zero();
  Mat3 A_sigma = Mat3::Zero();
  std::vector<Vec3> session_means_nT;
  Vec3 session_spread_sd_nT = Vec3::Zero();
  double cond_A = 1.0;
  Mat3 residual_rms_nT = Mat3::Zero();
  Vec3 residual_rms_axis_nT = Vec3::Zero();
  std::optional<double> loo_cv_rms_nT;  // none when some step determines its own prediction
  std::size_t n_steps = 0;
  // The uncertainty budget, where the analysis computed one (docs/calibration.md): expanded
  // uncertainties U at 95 % coverage and their coverage factors k, and the values' metrological
  // reading of A.
  std::optional<Decomposition> decomposition;
  std::optional<ParameterFigures> expanded;
  std::optional<ParameterFigures> coverage_factors;
  std::vector<Diagnostic> diagnostics;
  // How the intercepts were referenced: "session-referenced" | "paper" (empty in a fit stored
  // before estimators existed).
  std::string estimator;
  std::optional<Decomposition> decomposition_sigma;  // 1σ of the decomposition
  std::optional<ParameterFigures> degrees_of_freedom;
  std::vector<BudgetSource> budget;
  std::optional<Repeatability> repeatability;
  std::optional<NoiseFigures> noise;

  nlohmann::json to_json() const;
  static FitSummary from_json(const nlohmann::json& stored, const std::string& where);
};

struct ValidationRow {
  Vec3 true_nT = Vec3::Zero();
  Vec3 measured_nT = Vec3::Zero();
  Vec3 corrected_nT = Vec3::Zero();
  Vec3 error_nT = Vec3::Zero();
  double error_modulus_nT = 0.0;
  double limit_per_axis_nT = 0.0;
  bool passed = false;
  std::optional<Vec3> U_nT;  // expanded uncertainty of the corrected vector, where known
  // Under the stated decision rule: "pass", "fail" or "conditional" (the limit within U).
  std::string decision;
  // "in-session" (the vector was measured in a power session the calibration used) or
  // "after a fresh power-up"; empty in a validation stored before kinds existed.
  std::string kind;
};

struct ValidationFigures {
  double limit_per_axis_nT = 0.0;  // the strictest of the vectors' limits
  bool passed = false;
  double max_axis_error_nT = 0.0;
  double mean_modulus_nT = 0.0;
  double max_modulus_nT = 0.0;
};

struct Validation {
  ValidationFigures figures;
  std::vector<ValidationRow> vectors;
};

// The method every calibration follows, as a certificate cites it.
inline constexpr const char* kMethodReference =
    "Hao Dong, Sheng Tao, Chen Xiaoqian: The error correction of three-axis magnetometer "
    "measurement. Spacecraft Environment Engineering 28(5), 2011, pp. 463-466, "
    "doi:10.3969/j.issn.1673-1379.2011.05.012";

// The run's other models beside the reported one.
struct ModelComparison {
  std::string model;
  std::optional<ValidationFigures> validation;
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
};

// One earlier (or this) calibration of the same serial and model.
struct HistoryPoint {
  int64_t run = 0;
  std::string started;
  std::string station;  // the bench it was calibrated on
  Vec3 B0_nT = Vec3::Zero();
  Vec3 b_nT = Vec3::Zero();
  Mat3 A = Mat3::Identity();
  std::optional<bool> passed;
  std::optional<std::string> certificate;
  // The expanded uncertainty of this calibration's parameters, where it has one, or twice
  // its 1σ.
  ParameterFigures U;
  // The change from the previous calibration in units of the uncertainty of that change,
  // √(U_prev² + U²); absent for the first.
  std::optional<ParameterFigures> drift_in_U;
};

// The certificate of a completed calibration (its number is stored and never reused).
struct CertificateInfo {
  std::string number;
  std::string issued_at;           // ISO 8601 time of the first issue
  std::string calibration_date;    // YYYY-MM-DD: the day the run ended
  std::string recalibration_date;  // YYYY-MM-DD: the station's interval later
};

struct InstrumentIdentity {
  std::string model, serial, firmware;
};

struct RunInfo {
  int64_t id = 0;
  std::string uuid;
  std::string recipe;
  std::string recipe_sha256;
  std::string status;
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

struct Report {
  std::string serial;
  std::string model;
  FitSummary parameters;
  int64_t fit_id = 0;
  std::string fit_created_at;
  std::string fit_software_version;
  RunInfo run;
  std::optional<Validation> validation;
  std::vector<ModelComparison> comparison;
  std::vector<StepPoint> steps;
  std::vector<HistoryPoint> history;  // oldest first, at most kHistoryLength
  // The laboratory and reference standard, from the run's stored configuration.
  Station station;
  std::optional<CertificateInfo> certificate;
  // The conditions of the calibration the run recorded: the ambient temperature, when a
  // prompt of its recipe asked for it, and that prompt's log entry (who gave it, when).
  std::optional<double> ambient_temperature_C;
  std::string ambient_temperature_recorded;
};

// A fit's expanded uncertainties where the analysis gave them, else twice its 1σ: bands and
// drifts keep a coverage near 95 % either way.
ParameterFigures expanded_or_2sigma(const FitSummary& f);

// "22.5 °C (answered by A. Tech at …)" or "ambient temperature not recorded".
std::string environment_text(const Report& r);

// How many calibrations a report's history shows (the newest): a fixed length, so a report
// costs the same however many runs a serial has.
inline constexpr std::size_t kHistoryLength = 20;

// The prefix of a run's certificate number: the station's id (or "HB") and the year.
std::string certificate_prefix(const Station& station, const db::RunRecord& run);

// The decision rule of every validation vector's `decision` (docs/calibration.md): ILAC-G8
// guarded acceptance with a guard band of U. "pass": every |e_i| + U_i <= limit; "fail": some
// |e_i| - U_i > limit; "conditional": the limit lies within e ± U (or U is not determined and
// no axis fails). `passed` stays simple acceptance (|e_i| <= limit), which sets the exit status.
extern const char* const kDecisionRule;
std::string decide(const Vec3& error_nT, const std::optional<Vec3>& U_nT, double limit_per_axis_nT);
// Over a validation's vectors: "fail" if any fails, else "conditional" if any is, else "pass".
std::string overall_decision(const Validation& v);
// "in-session", "after a fresh power-up", "mixed", or "" when the rows do not say.
std::string overall_kind(const Validation& v);
// RMS of the per-axis errors over the vectors, per axis.
Vec3 rms_error_nT(const Validation& v);

// The report of the latest fit of `model` of a run (its primary model when empty).
// NotFoundError for an unknown run or an absent fit.
Report build_report(db::RunReader& store, int64_t run_id, const std::string& model);
// The completed dwells of a run with their statistics over the valid samples.
std::vector<StepPoint> completed_dwells(db::RunReader& store, int64_t run_id);

// The calibration document (`bench report --format json`, the input of `bench correct`).
nlohmann::json render_json(const Report& r);
// The Table-1 layout as plain text, for the terminal after a run.
std::string render_text(const Report& r);
// For a person, Markdown; every string from the run is escaped.
std::string render_markdown(const Report& r);
// Self-contained HTML with inline SVG plots; every string from the run is escaped.
std::string render_html(const Report& r);
// A4 PDF: the certificate of a completed calibration, or the report of any other run.
std::string render_pdf(const Report& r);

// The certificate's statement of conformity under its decision rule, and that rule, in words.
std::string conformity_statement(const Report& r);
std::string decision_rule_text(const Report& r);

// <dir>/<serial>/<serial>_<YYYYMMDD>_<first 8 of the run's UUID>: the reports' path without
// the extension.
std::string report_file_base(const Report& r, const std::string& dir);
// Writes the report in every format at report_file_base(); a file that exists already is
// never overwritten (InputError). Returns the path without the extension.
std::string write_report_files(const Report& r, const std::string& dir);

// Text from a run (serials, operator names, recipe names) is data, never markup: HTML
// entities for <>&"'. Every report passes such strings through this.
std::string html_escape(const std::string& s);

}  // namespace hb::bench
