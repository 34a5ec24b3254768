#include "quality.hpp"

#include "hb/app/quality_gate.hpp"
#include "hb/common/errors.hpp"
#include "hb/report/certificates.hpp"
#include "hb/report/control_charts.hpp"

namespace hb::server {

using nlohmann::json;

namespace {

// How many of the newest runs are looked through for drafts: a draft older than that has
// waited long enough to be found with `bench show`.
constexpr std::size_t kDraftSearch = 500;

report::FrozenLimits frozen_of(const analysis::StationProfile& station, const std::string& serial) {
  const auto it = station.control_limits.find(serial);
  return it == station.control_limits.end() ? report::FrozenLimits{} : it->second;
}

}  // namespace

json quality_state(db::RunReader& store, const analysis::StationProfile& station,
                   const std::string& now_iso) {
  json drafts = json::array();
  for (const auto& s : store.run_summaries(std::nullopt, kDraftSearch)) {
    if (!s.certificate) continue;
    const auto chain = report::certificate_chain(store, s.id);
    if (chain.empty() || chain.back().status != report::CertificateStatus::draft) continue;
    drafts.push_back({{"run", s.id},
                      {"serial", s.dut_serial},
                      {"certificate", chain.back().number},
                      {"amends", chain.back().amends ? json(*chain.back().amends) : json(nullptr)},
                      {"ended_at", s.ended_at ? json(*s.ended_at) : json(nullptr)}});
  }
  json standards = json::array();
  for (const auto& serial : station.check_standards) {
    json entry = {{"serial", serial}};
    try {
      const auto charts = report::build_control_charts(store, serial, frozen_of(station, serial));
      entry["in_control"] = charts.in_control;
      entry["latest_run"] = charts.latest_run ? json(*charts.latest_run) : json(nullptr);
      entry["runs"] = charts.parameters.empty() ? 0 : charts.parameters.front().points.size();
      entry["limits_set"] = !charts.parameters.empty() && charts.parameters.front().chart.limits;
    } catch (const common::NotFoundError&) {
      entry["in_control"] = nullptr;
      entry["runs"] = 0;
    }
    standards.push_back(entry);
  }
  const app::GateState gate = app::gate_state(store, station, now_iso);
  json out_of_control = json::array();
  for (const auto& o : gate.out_of_control)
    out_of_control.push_back({{"serial", o.serial},
                              {"parameter", o.parameter},
                              {"rule", o.rule},
                              {"run", o.run},
                              {"text", app::describe(o)}});
  return {{"drafts", drafts},
          {"check_standards", standards},
          {"parameters", report::chart_parameters()},
          {"gate",
           {{"open", gate.open()},
            {"out_of_control", out_of_control},
            {"overdue", gate.overdue},
            {"never_run", gate.never_run}}}};
}

std::optional<std::string> quality_chart_svg(db::RunReader& store,
                                             const analysis::StationProfile& station,
                                             const std::string& serial, const std::string& param) {
  try {
    const auto charts = report::build_control_charts(store, serial, frozen_of(station, serial));
    return report::render_control_charts_svg(charts, param);
  } catch (const common::NotFoundError&) {
    return std::nullopt;
  }
}

}  // namespace hb::server
