#include "hb/app/quality_gate.hpp"

#include <algorithm>
#include <chrono>

#include <fmt/format.h>

#include "hb/common/dates.hpp"
#include "hb/report/control_charts.hpp"

namespace hb::app {

std::string rule_text(const std::string& rule) {
  if (rule == "1") return "rule 1 (a point beyond 3σ)";
  if (rule == "2") return "rule 2 (2 of 3 beyond 2σ on one side)";
  if (rule == "3") return "rule 3 (4 of 5 beyond 1σ on one side)";
  if (rule == "4") return "rule 4 (8 in a row on one side)";
  if (rule == "trend") return "the trend rule (6 in a row rising or falling)";
  if (rule == "ewma") return "the EWMA rule (a drift of the weighted mean beyond its limits)";
  if (rule == "mr") return "the moving-range rule (a jump beyond the moving range's limit)";
  return "rule " + rule;
}

std::string describe(const OutOfControl& o) {
  return fmt::format("check standard {} is out of control: {} breaks {} at run {}", o.serial,
                     o.parameter, rule_text(o.rule), o.run);
}

GateState gate_state(db::RunReader& store, const analysis::StationProfile& station,
                     const std::string& now_iso) {
  GateState g;
  for (const auto& serial : station.check_standards) {
    const auto frozen_it = station.control_limits.find(serial);
    report::ControlCharts charts;
    try {
      charts = report::build_control_charts(
          store, serial,
          frozen_it == station.control_limits.end() ? report::FrozenLimits{} : frozen_it->second);
    } catch (const common::NotFoundError&) {
      g.never_run.push_back(serial);
      continue;
    }
    for (const auto& p : charts.parameters) {
      if (p.points.empty() || p.points.back().run != *charts.latest_run) continue;
      for (const auto& rule : p.chart.rules_at(p.points.size() - 1))
        if (std::find(station.gate_rules.begin(), station.gate_rules.end(), rule) !=
            station.gate_rules.end())
          g.out_of_control.push_back({serial, p.name, rule, *charts.latest_run});
    }
    if (station.check_interval_days && charts.latest_started) {
      const auto last = common::iso_day(*charts.latest_started);
      const auto now = common::iso_day(now_iso);
      if (last && now) {
        const auto days = (*now - *last).count();
        if (days > *station.check_interval_days)
          g.overdue.push_back(fmt::format(
              "check standard {} last run {} ({} days ago; station.check_interval_days is {})",
              serial, charts.latest_started->substr(0, 10), days, *station.check_interval_days));
      }
    }
  }
  return g;
}

}  // namespace hb::app
