#pragma once
// The report of one calibration (a run's latest fit of one model), as typed data built once
// from the store; every output format renders this model, none reads another's output.
#include <cstdint>
#include <optional>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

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

// The run's other models beside the reported one.
struct ModelComparison {
  std::string model;
  std::optional<ValidationFigures> validation;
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
  std::vector<HistoryPoint> history;  // oldest first
};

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

// Writes <dir>/<serial>/run-<id>.{md,html,json}; returns the path without the extension.
std::string write_report_files(const Report& r, const std::string& dir);

// Text from a run (serials, operator names, recipe names) is data, never markup: HTML
// entities for <>&"'. Every report passes such strings through this.
std::string html_escape(const std::string& s);

}  // namespace hb::bench
