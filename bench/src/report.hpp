#pragma once
// Reports per sensor serial, from a calibration document (analysis.hpp).
#include <string>

#include <nlohmann/json.hpp>

namespace hb::bench {

// Text from a run (serials, operator names, recipe names) is data, never markup: HTML
// entities for <>&"'. Every report passes such strings through this.
std::string html_escape(const std::string& s);

// The Table-1 layout as plain text, for the terminal after a run.
std::string validation_table_text(const nlohmann::json& document);
// The report for a person, Markdown; every string from the run is escaped.
std::string report_markdown(const nlohmann::json& document);
// Self-contained HTML with inline SVG plots; every string from the run is escaped.
std::string report_html(const nlohmann::json& document);

}  // namespace hb::bench
