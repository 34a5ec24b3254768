#include "hb/analysis/control_chart.hpp"

#include <cmath>

namespace hb::analysis {

namespace {

// The side of the center a point lies on beyond `k` sigma: +1, −1 or 0.
int side_beyond(double x, const ChartLimits& l, double k) {
  if (x > l.center + k * l.sigma) return 1;
  if (x < l.center - k * l.sigma) return -1;
  return 0;
}

// Whether at least `need` of the `window` points ending at `i` lie beyond k sigma on the side
// of point i, which must itself be one of them.
bool beyond_in_window(const std::vector<double>& v, std::size_t i, const ChartLimits& l, double k,
                      std::size_t window, std::size_t need) {
  if (i + 1 < window) return false;
  const int side = side_beyond(v[i], l, k);
  if (side == 0) return false;
  std::size_t n = 0;
  for (std::size_t j = i + 1 - window; j <= i; ++j) n += side_beyond(v[j], l, k) == side ? 1 : 0;
  return n >= need;
}

bool one_side_run(const std::vector<double>& v, std::size_t i, const ChartLimits& l,
                  std::size_t length) {
  if (i + 1 < length) return false;
  const int side = v[i] > l.center ? 1 : v[i] < l.center ? -1 : 0;
  if (side == 0) return false;
  for (std::size_t j = i + 1 - length; j <= i; ++j)
    if ((v[j] > l.center ? 1 : v[j] < l.center ? -1 : 0) != side) return false;
  return true;
}

bool monotone_run(const std::vector<double>& v, std::size_t i, std::size_t length) {
  if (i + 1 < length) return false;
  bool up = true, down = true;
  for (std::size_t j = i + 2 - length; j <= i; ++j) {
    up = up && v[j] > v[j - 1];
    down = down && v[j] < v[j - 1];
  }
  return up || down;
}

}  // namespace

std::vector<std::string> ControlChart::rules_at(std::size_t index) const {
  std::vector<std::string> out;
  for (const auto& v : violations)
    if (v.index == index) out.push_back(v.rule);
  return out;
}

ControlChart control_chart(const std::vector<double>& values,
                           const std::optional<ChartLimits>& frozen) {
  ControlChart c;
  c.values = values;
  for (std::size_t i = 1; i < values.size(); ++i)
    c.moving_range.push_back(std::abs(values[i] - values[i - 1]));
  if (frozen) {
    c.limits = frozen;
    c.frozen = true;
    c.mr_center = frozen->sigma * kD2;
  } else if (values.size() >= kBaselineRuns) {
    c.baseline_points = kBaselineRuns;
    double sum = 0.0;
    for (std::size_t i = 0; i < kBaselineRuns; ++i) sum += values[i];
    double mr = 0.0;
    for (std::size_t i = 1; i < kBaselineRuns; ++i) mr += c.moving_range[i - 1];
    c.mr_center = mr / static_cast<double>(kBaselineRuns - 1);
    c.limits = ChartLimits{sum / static_cast<double>(kBaselineRuns), c.mr_center / kD2};
  }
  if (!c.limits) return c;
  const ChartLimits& l = *c.limits;
  // D4 for ranges of two (ASTM E2587): the moving range's upper limit.
  c.mr_ucl = 3.267 * c.mr_center;
  c.ewma_limit = 3.0 * l.sigma * std::sqrt(kEwmaLambda / (2.0 - kEwmaLambda));
  double z = l.center;
  for (const double x : values) {
    z = kEwmaLambda * x + (1.0 - kEwmaLambda) * z;
    c.ewma.push_back(z);
  }
  // The baseline set the limits; the rules watch what came after it. A frozen baseline
  // watches every point.
  for (std::size_t i = c.baseline_points; i < values.size(); ++i) {
    auto flag = [&](const char* rule) { c.violations.push_back({i, rule}); };
    if (side_beyond(values[i], l, 3.0) != 0) flag("1");
    if (beyond_in_window(values, i, l, 2.0, 3, 2)) flag("2");
    if (beyond_in_window(values, i, l, 1.0, 5, 4)) flag("3");
    if (one_side_run(values, i, l, 8)) flag("4");
    if (monotone_run(values, i, 6)) flag("trend");
    if (std::abs(c.ewma[i] - l.center) > c.ewma_limit) flag("ewma");
    if (i > 0 && c.mr_ucl > 0.0 && c.moving_range[i - 1] > c.mr_ucl) flag("mr");
  }
  return c;
}

}  // namespace hb::analysis
