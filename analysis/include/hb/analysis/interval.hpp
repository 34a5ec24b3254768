#pragma once
// A recalibration interval from a serial's own history, in the spirit of ILAC-G24's
// control-chart method: each parameter's drift per day, fitted to its calibrations, against
// the uncertainty it is certified with; the interval is how long the fastest significant
// drift takes to use up that uncertainty. Pure: points in, the proposal and its reasons out.
#include <cstddef>
#include <map>
#include <optional>
#include <string>
#include <vector>

namespace hb::analysis {

struct DriftPoint {
  double t_days = 0.0;  // since any fixed day
  double value = 0.0;
  double U = 0.0;  // its expanded uncertainty
};

struct ParameterDrift {
  std::string name;
  std::size_t n = 0;
  double slope_per_day = 0.0;
  double slope_se = 0.0;  // the slope's standard error from the scatter about the line
  double U = 0.0;         // the mean expanded uncertainty of its calibrations
  // beyond Student's t (95 %, two-sided, n - 2 degrees of freedom) standard errors, from 3
  // calibrations or more
  bool significant = false;
  std::optional<double> days_to_U;  // U / |slope|, for a significant drift
};

struct IntervalProposal {
  std::vector<ParameterDrift> parameters;  // by name
  double span_days = 0.0;                  // from the first calibration to the last
  // The proposal: the shortest days_to_U; none when nothing drifts significantly (then the
  // history supports at least its span) or there are fewer than 3 calibrations.
  std::optional<double> days;
  std::string limiting;  // the parameter that sets it
};

// Calibrations fewer than this propose nothing.
inline constexpr std::size_t kIntervalMinCalibrations = 3;

IntervalProposal propose_interval(const std::map<std::string, std::vector<DriftPoint>>& points);

}  // namespace hb::analysis
