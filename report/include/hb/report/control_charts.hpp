#pragma once
// The control charts of a check standard (docs/quality.md): every completed run of its serial,
// oldest first, gives one point per parameter (its primary model's latest fit and validation),
// charted by analysis::control_chart; drawn with the reports' own plotting code.
#include <cmath>
#include <cstdint>
#include <map>
#include <optional>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "hb/analysis/control_chart.hpp"
#include "hb/analysis/interval.hpp"
#include "hb/db/reader.hpp"

namespace hb::report {

struct ChartPoint {
  int64_t run = 0;
  std::string started;
  double value = 0.0;
  std::optional<double> U;  // the parameter's expanded uncertainty in that run, where known
};

struct ParameterChart {
  std::string name;   // B0_x_nT, scale_x, nonorth_yz_deg, validation_rms_nT, …
  std::string label;  // for a person, with the unit
  std::vector<ChartPoint> points;
  analysis::ControlChart chart;
};

struct ControlCharts {
  std::string serial;
  std::vector<ParameterChart> parameters;
  // The serial's latest run breaks no rule on any parameter (true while no limits are set).
  bool in_control = true;
  std::optional<int64_t> latest_run;
  std::optional<std::string> latest_started;
};

// The parameters every chart set has, in order: B0 per axis, the scales, the
// non-orthogonality angles and the validation's rms error.
const std::vector<std::string>& chart_parameters();

// Frozen limits by parameter name, for the serial (a lab's stated baseline).
using FrozenLimits = std::map<std::string, analysis::ChartLimits>;

// NotFoundError when the serial has no completed run with a fit.
ControlCharts build_control_charts(db::RunReader& store, const std::string& serial,
                                   const FrozenLimits& frozen = {});

// {"serial", "in_control", "latest_run", "parameters": {NAME: {"center", "ucl", "lcl",
// "sigma", "frozen", "baseline_runs", "points": [{"run", "started", "value", "U"}],
// "violations": [{"run", "rule"}]}}}; `only`: that parameter alone.
nlohmann::json control_charts_json(const ControlCharts& c, const std::string& only = "");
// The individuals and moving-range charts of each parameter (or of `only`), stacked.
std::string render_control_charts_svg(const ControlCharts& c, const std::string& only = "");
// A4 pages, two parameters to a page.
std::string render_control_charts_pdf(const ControlCharts& c, const std::string& only = "");

// The recalibration interval the serial's completed calibrations support (their primary
// model's latest fits, by the day each run started), B0, the scales and the
// non-orthogonality angles each against its U; up to `up_to_run` when given.
analysis::IntervalProposal history_interval(db::RunReader& store, const std::string& serial,
                                            std::optional<int64_t> up_to_run = std::nullopt);
// The proposal and its reasons, in lines for a person.
std::string interval_text(const analysis::IntervalProposal& p, const std::string& serial);
nlohmann::json interval_json(const analysis::IntervalProposal& p, const std::string& serial);

// A travelling sensor's latest completed run on each bench, compared parameter by parameter:
// En = |x₁ − x₂| / √(U₁² + U₂²) for every pair of benches, |En| > 1 flagged.
struct BenchResult {
  std::string station;
  int64_t run = 0;
  std::string started;
};
struct EnNumber {
  std::string parameter;
  std::size_t first = 0, second = 0;  // indices into BenchComparison::benches
  double difference = 0.0;            // second − first
  double U = 0.0;                     // √(U₁² + U₂²)
  double En = 0.0;
  bool flagged() const { return std::abs(En) > 1.0; }
};
struct BenchComparison {
  std::string serial;
  std::vector<BenchResult> benches;  // by station id
  std::vector<EnNumber> numbers;
  bool any_flagged() const;
};
BenchComparison compare_benches(db::RunReader& store, const std::string& serial);
std::string comparison_text(const BenchComparison& c);
nlohmann::json comparison_json(const BenchComparison& c);

}  // namespace hb::report
