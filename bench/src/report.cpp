#include "report.hpp"

#include <fmt/format.h>

namespace hb::bench {

namespace {

using nlohmann::json;

// HTML entities (html_escape), then a backslash before Markdown's own punctuation and no
// line breaks, so a string from the run can neither open a tag nor start a table cell.
std::string md_escape(const std::string& s) {
  std::string out;
  for (char c : html_escape(s)) {
    switch (c) {
      case '\n':
      case '\r':
        out += ' ';
        break;
      case '\\':
      case '`':
      case '*':
      case '_':
      case '[':
      case ']':
      case '|':
      case '!':
      case '(':
      case ')':
      case '{':
      case '}':
        out += '\\';
        out += c;
        break;
      default:
        out += c;
    }
  }
  return out;
}

std::string str(const json& j) {
  if (j.is_string()) return j.get<std::string>();
  if (j.is_null()) return "";
  return j.dump();
}

std::string vec1(const json& v) {
  return fmt::format("({:.1f}, {:.1f}, {:.1f})", v[0].get<double>(), v[1].get<double>(),
                     v[2].get<double>());
}
std::string vec0(const json& v) {
  return fmt::format("({:.0f}, {:.0f}, {:.0f})", v[0].get<double>(), v[1].get<double>(),
                     v[2].get<double>());
}

std::string pass_word(bool p) { return p ? "PASS" : "FAIL"; }

}  // namespace

std::string validation_table_text(const json& doc) {
  std::string out;
  const auto& p = doc.at("parameters");
  out +=
      fmt::format("Calibration of {} (model {}):\n", str(doc.at("serial")), str(doc.at("model")));
  out += fmt::format("  B0 = {} nT\n", vec1(p.at("B0_nT")));
  out += fmt::format("  b  = ({:.4f}, {:.4f}, {:.4f}) nT\n", p["b_nT"][0].get<double>(),
                     p["b_nT"][1].get<double>(), p["b_nT"][2].get<double>());
  out += "  A  =";
  for (int i = 0; i < 3; ++i) {
    const auto& r = p.at("A")[static_cast<std::size_t>(i)];
    out += fmt::format("{}| {:8.4f} {:8.4f} {:8.4f} |\n", i == 0 ? " " : "       ",
                       r[0].get<double>(), r[1].get<double>(), r[2].get<double>());
  }
  if (!doc.contains("validation")) return out + "  (no validation steps in this run)\n";
  const auto& v = doc["validation"];
  out += fmt::format("\nValidation (Table 1), limit {:.1f} nT per axis:\n",
                     v.at("limit_per_axis_nT").get<double>());
  out += fmt::format("  {:<22} {:<28} {:>9}  {:<28} {}\n", "true input (nT)", "corrected (nT)",
                     "|e| (nT)", "measured (nT)", "");
  for (const auto& x : v.at("vectors"))
    out += fmt::format("  {:<22} {:<28} {:>9.1f}  {:<28} {}\n", vec0(x.at("true_nT")),
                       vec1(x.at("corrected_nT")), x.at("error_modulus_nT").get<double>(),
                       vec1(x.at("measured_nT")), pass_word(x.at("passed").get<bool>()));
  out += fmt::format("  max per-axis error {:.1f} nT, mean |e| {:.1f} nT, max |e| {:.1f} nT: {}\n",
                     v.at("max_axis_error_nT").get<double>(), v.at("mean_modulus_nT").get<double>(),
                     v.at("max_modulus_nT").get<double>(), pass_word(v.at("passed").get<bool>()));
  if (doc.contains("comparison") && doc["comparison"].size() > 1) {
    out += "\nModels compared:\n";
    for (const auto& c : doc["comparison"]) {
      if (!c.contains("passed")) {
        out += fmt::format("  {:<11} (not validated)\n", str(c.at("model")));
        continue;
      }
      out +=
          fmt::format("  {:<11} max per-axis error {:6.1f} nT, mean |e| {:6.1f} nT: {}\n",
                      str(c.at("model")), c.at("max_axis_error_nT").get<double>(),
                      c.at("mean_modulus_nT").get<double>(), pass_word(c.at("passed").get<bool>()));
    }
  }
  return out;
}

std::string report_markdown(const json& doc) {
  const auto& run = doc.at("run");
  const auto& p = doc.at("parameters");
  const auto& u = doc.at("uncertainties");
  std::string out;
  out += fmt::format("# Calibration report: sensor {}\n\n", md_escape(str(doc.at("serial"))));
  const bool passed = doc.contains("validation") && doc["validation"].value("passed", false);
  out += fmt::format("**Result: {}** (model `{}`, run {} of {})\n\n",
                     doc.contains("validation") ? pass_word(passed) : "NOT VALIDATED",
                     md_escape(str(doc.at("model"))), str(run.at("id")),
                     md_escape(str(run.at("started"))));
  out += "## Parameters\n\n";
  out += "| axis | B0 (nT) | b (nT) | A row |\n|---|---|---|---|\n";
  static const char* kAxis[] = {"x", "y", "z"};
  for (std::size_t i = 0; i < 3; ++i) {
    const auto& a = p.at("A")[i];
    const auto& sa = u.at("A")[i];
    out += fmt::format(
        "| {} | {:.2f} ± {:.2f} | {:.4f} ± {:.2f} | {:.5f} ± {:.5f}, {:.5f} ± {:.5f}, {:.5f} ± "
        "{:.5f} |\n",
        kAxis[i], p["B0_nT"][i].get<double>(), u["B0_nT"][i].get<double>(),
        p["b_nT"][i].get<double>(), u["b_nT"][i].get<double>(), a[0].get<double>(),
        sa[0].get<double>(), a[1].get<double>(), sa[1].get<double>(), a[2].get<double>(),
        sa[2].get<double>());
  }
  out += fmt::format("\ncond(A) = {:.4f}. Uncertainties are 1σ.",
                     doc.at("fit").at("cond_A").get<double>());
  if (p.contains("b_ij_nT")) {
    out +=
        " b_ij (nT, row i = output axis, column j = excited axis):\n\n| | x | y | z "
        "|\n|---|---|---|---|\n";
    for (std::size_t i = 0; i < 3; ++i)
      out += fmt::format("| {} | {:.3f} | {:.3f} | {:.3f} |\n", kAxis[i],
                         p["b_ij_nT"][i][0].get<double>(), p["b_ij_nT"][i][1].get<double>(),
                         p["b_ij_nT"][i][2].get<double>());
  } else {
    out += "\n";
  }
  const auto& zf = doc.at("zero_field");
  if (!zf.at("session_means_nT").empty()) {
    out +=
        "\n## Zero-field sessions (paper Fig. 1)\n\n| session | x (nT) | y (nT) | z (nT) "
        "|\n|---|---|---|---|\n";
    int k = 1;
    for (const auto& m : zf["session_means_nT"])
      out += fmt::format("| {} | {:.2f} | {:.2f} | {:.2f} |\n", k++, m[0].get<double>(),
                         m[1].get<double>(), m[2].get<double>());
    out += fmt::format("| spread (sd) | {:.2f} | {:.2f} | {:.2f} |\n",
                       zf["spread_sd_nT"][0].get<double>(), zf["spread_sd_nT"][1].get<double>(),
                       zf["spread_sd_nT"][2].get<double>());
  }
  if (doc.contains("validation")) {
    const auto& v = doc["validation"];
    out += fmt::format("\n## Validation (paper Table 1), limit {:.1f} nT per axis\n\n",
                       v.at("limit_per_axis_nT").get<double>());
    out +=
        "| true input (nT) | corrected (nT) | error (nT) | error modulus (nT) | measured (nT) | "
        "result |\n";
    out += "|---|---|---|---|---|---|\n";
    for (const auto& x : v.at("vectors"))
      out += fmt::format("| {} | {} | {} | {:.1f} | {} | {} |\n", vec0(x.at("true_nT")),
                         vec1(x.at("corrected_nT")), vec1(x.at("error_nT")),
                         x.at("error_modulus_nT").get<double>(), vec1(x.at("measured_nT")),
                         pass_word(x.at("passed").get<bool>()));
    out += fmt::format(
        "\nLargest per-axis error {:.1f} nT; mean error modulus {:.1f} nT; largest {:.1f} nT.\n",
        v.at("max_axis_error_nT").get<double>(), v.at("mean_modulus_nT").get<double>(),
        v.at("max_modulus_nT").get<double>());
  }
  if (doc.contains("comparison") && doc["comparison"].size() > 1) {
    out +=
        "\n## Models compared\n\n| model | largest per-axis error (nT) | mean modulus (nT) | "
        "result |\n|---|---|---|---|\n";
    for (const auto& c : doc["comparison"]) {
      if (!c.contains("passed")) continue;
      out +=
          fmt::format("| {} | {:.1f} | {:.1f} | {} |\n", md_escape(str(c.at("model"))),
                      c.at("max_axis_error_nT").get<double>(),
                      c.at("mean_modulus_nT").get<double>(), pass_word(c.at("passed").get<bool>()));
    }
  }
  out += "\n## Provenance\n\n";
  const auto& ins = run.at("instruments");
  out += fmt::format("- run: {} (uuid {}), status {}\n", str(run.at("id")),
                     md_escape(str(run.at("uuid"))), md_escape(str(run.at("status"))));
  out += fmt::format("- recipe: {} (sha256 {})\n", md_escape(str(run.at("recipe"))),
                     md_escape(str(run.at("recipe_sha256"))));
  out += fmt::format("- started {}, ended {}\n", md_escape(str(run.at("started"))),
                     md_escape(str(run.at("ended"))));
  out += fmt::format("- operator: {}\n", md_escape(str(run.at("operator"))));
  out +=
      fmt::format("- coil controller: {} {} ({})\n", md_escape(str(ins["coil"]["model"])),
                  md_escape(str(ins["coil"]["serial"])), md_escape(str(ins["coil"]["firmware"])));
  out += fmt::format("- magnetometer: {} {} ({})\n", md_escape(str(ins["magnetometer"]["model"])),
                     md_escape(str(ins["magnetometer"]["serial"])),
                     md_escape(str(ins["magnetometer"]["firmware"])));
  out += fmt::format("- software: helmholtz-bench {}; fit {} at {}\n",
                     md_escape(str(run.at("software_version"))), str(doc["fit"]["id"]),
                     md_escape(str(doc["fit"]["created_at"])));
  return out;
}

}  // namespace hb::bench
