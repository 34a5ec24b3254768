// The control chart's limits and rules on sequences whose answer is known by construction, and
// how often the rules fire on a process in control.
#include <gtest/gtest.h>

#include <algorithm>
#include <random>
#include <vector>

#include "hb/analysis/control_chart.hpp"

namespace hb::analysis {
namespace {

// A baseline alternating ±1 about 10: every moving range is 2, so σ = 2 / 1.128.
std::vector<double> baseline() {
  std::vector<double> v;
  for (std::size_t i = 0; i < kBaselineRuns; ++i) v.push_back(i % 2 ? 11.0 : 9.0);
  return v;
}

bool breaks(const ControlChart& c, std::size_t index, const std::string& rule) {
  const auto rules = c.rules_at(index);
  return std::find(rules.begin(), rules.end(), rule) != rules.end();
}

TEST(ControlChart, TheFirstTwentyPointsSetTheLimitsFromTheirMovingRange) {
  auto v = baseline();
  v.pop_back();
  EXPECT_FALSE(control_chart(v).limits);  // 19 points: no limits, nothing flagged
  const auto c = control_chart(baseline());
  ASSERT_TRUE(c.limits);
  EXPECT_DOUBLE_EQ(c.limits->center, 10.0);
  EXPECT_DOUBLE_EQ(c.limits->sigma, 2.0 / kD2);
  EXPECT_DOUBLE_EQ(c.mr_ucl, 3.267 * 2.0);
  EXPECT_TRUE(c.violations.empty());
}

TEST(ControlChart, EachRuleFlagsWhatItDescribes) {
  const double s = 2.0 / kD2;
  auto with = [&](std::vector<double> tail) {
    auto v = baseline();
    v.insert(v.end(), tail.begin(), tail.end());
    return control_chart(v);
  };
  const std::size_t n = kBaselineRuns;
  // Rule 1: one point beyond 3σ (and its jump from the baseline's last point, 11, beyond the
  // moving range's limit).
  auto c = with({10.0 - 3.2 * s});
  EXPECT_TRUE(breaks(c, n, "1"));
  EXPECT_TRUE(breaks(c, n, "mr"));
  // Rule 2: two of three beyond 2σ on one side, neither beyond 3σ.
  c = with({10.0 + 2.5 * s, 10.0, 10.0 + 2.5 * s});
  EXPECT_FALSE(breaks(c, n, "2"));
  EXPECT_TRUE(breaks(c, n + 2, "2"));
  EXPECT_FALSE(breaks(c, n + 2, "1"));
  // Rule 3: four of five beyond 1σ on one side.
  c = with({10.0 - 1.5 * s, 10.0 - 1.5 * s, 10.0, 10.0 - 1.5 * s, 10.0 - 1.5 * s});
  EXPECT_FALSE(breaks(c, n + 3, "3"));
  EXPECT_TRUE(breaks(c, n + 4, "3"));
  // Rule 4: eight on one side, close to the center (the side the baseline's last point, 11,
  // is not on).
  c = with(std::vector<double>(8, 10.0 - 0.2 * s));
  EXPECT_FALSE(breaks(c, n + 6, "4"));
  EXPECT_TRUE(breaks(c, n + 7, "4"));
  // Trend: six rising, well inside 1σ.
  c = with({9.6, 9.7, 9.8, 9.9, 10.0, 10.1});
  EXPECT_TRUE(breaks(c, n + 5, "trend"));
  EXPECT_FALSE(breaks(c, n + 4, "trend"));
  EXPECT_TRUE(c.rules_at(n + 5).size() == 1) << "only the trend";
}

TEST(ControlChart, TheEwmaSeesASteadyDriftBeforeAPointLeavesTheLimits) {
  const double s = 2.0 / kD2;
  auto v = baseline();
  // The baseline's last point is 11; a noiseless drift of σ/4 per run from the center.
  std::size_t first_ewma = 0, first_beyond = 0;
  for (int k = 1; k <= 20; ++k) v.push_back(10.0 + 0.25 * s * k);
  const auto c = control_chart(v);
  for (std::size_t i = kBaselineRuns; i < v.size(); ++i) {
    if (!first_ewma && breaks(c, i, "ewma")) first_ewma = i;
    if (!first_beyond && breaks(c, i, "1")) first_beyond = i;
  }
  ASSERT_NE(first_ewma, 0u);
  ASSERT_NE(first_beyond, 0u);
  EXPECT_LT(first_ewma, first_beyond);
}

TEST(ControlChart, FrozenLimitsWatchEveryPoint) {
  const auto c = control_chart({10.0, 10.0, 30.0}, ChartLimits{10.0, 1.0});
  EXPECT_TRUE(c.frozen);
  EXPECT_EQ(c.baseline_points, 0u);
  EXPECT_TRUE(breaks(c, 2, "1"));
  EXPECT_TRUE(c.rules_at(0).empty());
}

// On a process in control, each rule still fires now and then, the more so as the limits come
// from 20 points only: over 4 000 charts of 50 normal points, each point after the baseline
// breaks rule 1 about 1 % of the time, and some rule about 7 % of the time. Ten parameters
// charted per check standard make that about one check run in two with some rule broken, and
// one in ten with rule 1: why the gate closes on rule 1 alone unless the lab names more
// (docs/quality.md, "False alarms"). The bounds are loose on purpose (4 000 charts give each
// rate to a few tenths of a percent): rule 1 well under 2 %, the seven together well over 4 %.
TEST(ControlChart, OnAProcessInControlRuleOneAloneRarelyFiresAndTheSevenRulesOften) {
  std::mt19937_64 gen(7);
  std::normal_distribution<double> noise(0.0, 1.0);
  double points = 0, rule_one = 0, any_rule = 0;
  for (int chart = 0; chart < 4000; ++chart) {
    std::vector<double> values(50);
    for (auto& v : values) v = noise(gen);
    const ControlChart c = control_chart(values);
    for (std::size_t i = kBaselineRuns; i < values.size(); ++i) {
      const auto rules = c.rules_at(i);
      points += 1;
      any_rule += rules.empty() ? 0 : 1;
      rule_one += std::count(rules.begin(), rules.end(), "1") > 0 ? 1 : 0;
    }
  }
  RecordProperty("rule_1_rate", std::to_string(rule_one / points));
  RecordProperty("any_rule_rate", std::to_string(any_rule / points));
  EXPECT_LT(rule_one / points, 0.02);
  EXPECT_GT(rule_one / points, 0.0027) << "no fewer than with the true σ";
  EXPECT_GT(any_rule / points, 0.04);
}

}  // namespace
}  // namespace hb::analysis
