#pragma once
// A control chart of one parameter of a check standard (ISO/IEC 17025 7.7.1): individuals with
// their moving range, limits from a baseline of the first runs (or frozen ones the lab
// states), the Western Electric rules, a run of steady rises or falls, and an EWMA that sees a
// slow drift before a single point leaves the limits. Pure: values in, limits and violations
// out.
#include <cstddef>
#include <optional>
#include <string>
#include <vector>

namespace hb::analysis {

// How many runs set a chart's limits when the lab states none (the usual minimum for an
// individuals chart).
inline constexpr std::size_t kBaselineRuns = 20;

struct ChartLimits {
  double center = 0.0;
  double sigma = 0.0;  // the process's standard deviation; UCL/LCL = center ± 3σ
  bool operator==(const ChartLimits&) const = default;
};

// A rule a point breaks, with the rule's name:
//   "1"      beyond 3σ;
//   "2"      2 of 3 in a row beyond 2σ on one side;
//   "3"      4 of 5 in a row beyond 1σ on one side;
//   "4"      8 in a row on one side of the center;
//   "trend"  6 in a row rising, or falling;
//   "ewma"   the exponentially weighted mean (λ = 0.2) beyond its 3σ limits;
//   "mr"     a moving range beyond its upper limit (3.267 × the mean moving range).
struct ChartViolation {
  std::size_t index = 0;  // of the point
  std::string rule;
};

struct ControlChart {
  std::vector<double> values;
  // None while fewer than kBaselineRuns points exist and no frozen limits are given.
  std::optional<ChartLimits> limits;
  bool frozen = false;               // the limits are the lab's, not the first runs'
  std::size_t baseline_points = 0;   // the first points that set the limits (0 when frozen)
  std::vector<double> moving_range;  // |x_i − x_{i−1}|, from the second point
  double mr_center = 0.0, mr_ucl = 0.0;
  std::vector<double> ewma;
  double ewma_limit = 0.0;  // the EWMA's asymptotic half-width, 3σ·√(λ/(2−λ))
  // Every rule every point after the baseline breaks, by point, then by rule.
  std::vector<ChartViolation> violations;
  double ucl() const { return limits ? limits->center + 3.0 * limits->sigma : 0.0; }
  double lcl() const { return limits ? limits->center - 3.0 * limits->sigma : 0.0; }
  // The rules the point `index` breaks.
  std::vector<std::string> rules_at(std::size_t index) const;
};

// d2 of a moving range of two: σ = mean moving range / 1.128.
inline constexpr double kD2 = 1.128;
inline constexpr double kEwmaLambda = 0.2;

ControlChart control_chart(const std::vector<double>& values,
                           const std::optional<ChartLimits>& frozen = std::nullopt);

}  // namespace hb::analysis
