#pragma once
// What the station's quality card shows (docs/quality.md): drafts awaiting approval, each
// check standard's state and charts, the gate, and overdue checks.
#include <optional>
#include <string>

#include <nlohmann/json.hpp>

#include "hb/analysis/station_profile.hpp"
#include "hb/db/reader.hpp"

namespace hb::server {

// {"drafts": [{"run", "serial", "certificate", "amends", "ended_at"}],
//  "check_standards": [{"serial", "in_control", "latest_run", "runs", "parameters"}],
//  "gate": {"open", "out_of_control": [{"serial", "parameter", "rule", "run", "text"}],
//           "overdue": [...], "never_run": [...]}}
nlohmann::json quality_state(db::RunReader& store, const analysis::StationProfile& station,
                             const std::string& now_iso);

// The control charts of `serial` as SVG (one parameter, or every one when empty); none when
// the serial has no run to chart.
std::optional<std::string> quality_chart_svg(db::RunReader& store,
                                             const analysis::StationProfile& station,
                                             const std::string& serial, const std::string& param);

}  // namespace hb::server
