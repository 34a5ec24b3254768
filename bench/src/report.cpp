// The report as text: the terminal's Table-1 layout, and Markdown.
#include <fmt/format.h>

#include "hb/bench/files.hpp"
#include "hb/bench/report.hpp"

namespace hb::bench {

namespace {

constexpr const char* kAxis[] = {"x", "y", "z"};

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

std::string vec1(const Vec3& v) {
  return fmt::format("({:.1f}, {:.1f}, {:.1f})", v[0], v[1], v[2]);
}
std::string vec0(const Vec3& v) {
  return fmt::format("({:.0f}, {:.0f}, {:.0f})", v[0], v[1], v[2]);
}
std::string pass_word(bool p) { return p ? "PASS" : "FAIL"; }

std::string text_parameters(const Report& r) {
  const FitSummary& p = r.parameters;
  std::string out = fmt::format("Calibration of {} (model {}):\n", r.serial, r.model);
  out += fmt::format("  B0 = {} nT\n", vec1(p.B0_nT));
  out += fmt::format("  b  = ({:.4f}, {:.4f}, {:.4f}) nT\n", p.b_nT[0], p.b_nT[1], p.b_nT[2]);
  out += "  A  =";
  for (int i = 0; i < 3; ++i)
    out += fmt::format("{}| {:8.4f} {:8.4f} {:8.4f} |\n", i == 0 ? " " : "       ", p.A(i, 0),
                       p.A(i, 1), p.A(i, 2));
  return out;
}

std::string text_validation(const Validation& v) {
  const ValidationFigures& f = v.figures;
  std::string out =
      fmt::format("\nValidation (Table 1), limit {:.1f} nT per axis:\n", f.limit_per_axis_nT);
  out += fmt::format("  {:<22} {:<28} {:>9}  {:<28} {}\n", "true input (nT)", "corrected (nT)",
                     "|e| (nT)", "measured (nT)", "");
  for (const auto& x : v.vectors)
    out +=
        fmt::format("  {:<22} {:<28} {:>9.1f}  {:<28} {}\n", vec0(x.true_nT), vec1(x.corrected_nT),
                    x.error_modulus_nT, vec1(x.measured_nT), pass_word(x.passed));
  out += fmt::format("  max per-axis error {:.1f} nT, mean |e| {:.1f} nT, max |e| {:.1f} nT: {}\n",
                     f.max_axis_error_nT, f.mean_modulus_nT, f.max_modulus_nT, pass_word(f.passed));
  return out;
}

std::string text_comparison(const std::vector<ModelComparison>& models) {
  std::string out = "\nModels compared:\n";
  for (const auto& c : models) {
    if (!c.validation) {
      out += fmt::format("  {:<11} (not validated)\n", c.model);
      continue;
    }
    out += fmt::format("  {:<11} max per-axis error {:6.1f} nT, mean |e| {:6.1f} nT: {}\n", c.model,
                       c.validation->max_axis_error_nT, c.validation->mean_modulus_nT,
                       pass_word(c.validation->passed));
  }
  return out;
}

std::string md_parameters(const Report& r) {
  const FitSummary& p = r.parameters;
  std::string out = "## Parameters\n\n| axis | B0 (nT) | b (nT) | A row |\n|---|---|---|---|\n";
  for (int i = 0; i < 3; ++i)
    out += fmt::format(
        "| {} | {:.2f} ± {:.2f} | {:.4f} ± {:.2f} | {:.5f} ± {:.5f}, {:.5f} ± {:.5f}, {:.5f} ± "
        "{:.5f} |\n",
        kAxis[i], p.B0_nT[i], p.B0_sigma_nT[i], p.b_nT[i], p.b_sigma_nT[i], p.A(i, 0),
        p.A_sigma(i, 0), p.A(i, 1), p.A_sigma(i, 1), p.A(i, 2), p.A_sigma(i, 2));
  out += fmt::format("\ncond(A) = {:.4f}. Uncertainties are 1σ.", p.cond_A);
  if (p.b_ij_nT) {
    out +=
        " b_ij (nT, row i = output axis, column j = excited axis):\n\n| | x | y | z "
        "|\n|---|---|---|---|\n";
    for (int i = 0; i < 3; ++i)
      out += fmt::format("| {} | {:.3f} | {:.3f} | {:.3f} |\n", kAxis[i], (*p.b_ij_nT)(i, 0),
                         (*p.b_ij_nT)(i, 1), (*p.b_ij_nT)(i, 2));
  } else {
    out += "\n";
  }
  return out;
}

std::string md_zero_field(const FitSummary& p) {
  if (p.session_means_nT.empty()) return "";
  std::string out =
      "\n## Zero-field sessions (paper Fig. 1)\n\n| session | x (nT) | y (nT) | z (nT) "
      "|\n|---|---|---|---|\n";
  int k = 1;
  for (const auto& m : p.session_means_nT)
    out += fmt::format("| {} | {:.2f} | {:.2f} | {:.2f} |\n", k++, m[0], m[1], m[2]);
  out += fmt::format("| spread (sd) | {:.2f} | {:.2f} | {:.2f} |\n", p.session_spread_sd_nT[0],
                     p.session_spread_sd_nT[1], p.session_spread_sd_nT[2]);
  return out;
}

std::string md_validation(const Validation& v) {
  const ValidationFigures& f = v.figures;
  std::string out = fmt::format("\n## Validation (paper Table 1), limit {:.1f} nT per axis\n\n",
                                f.limit_per_axis_nT);
  out +=
      "| true input (nT) | corrected (nT) | error (nT) | error modulus (nT) | measured (nT) | "
      "result |\n|---|---|---|---|---|---|\n";
  for (const auto& x : v.vectors)
    out +=
        fmt::format("| {} | {} | {} | {:.1f} | {} | {} |\n", vec0(x.true_nT), vec1(x.corrected_nT),
                    vec1(x.error_nT), x.error_modulus_nT, vec1(x.measured_nT), pass_word(x.passed));
  out += fmt::format(
      "\nLargest per-axis error {:.1f} nT; mean error modulus {:.1f} nT; largest {:.1f} nT.\n",
      f.max_axis_error_nT, f.mean_modulus_nT, f.max_modulus_nT);
  return out;
}

std::string md_comparison(const std::vector<ModelComparison>& models) {
  std::string out =
      "\n## Models compared\n\n| model | largest per-axis error (nT) | mean modulus (nT) | "
      "result |\n|---|---|---|---|\n";
  for (const auto& c : models)
    if (c.validation)
      out += fmt::format("| {} | {:.1f} | {:.1f} | {} |\n", md_escape(c.model),
                         c.validation->max_axis_error_nT, c.validation->mean_modulus_nT,
                         pass_word(c.validation->passed));
  return out;
}

std::string md_provenance(const Report& r) {
  const RunInfo& run = r.run;
  std::string out = "\n## Provenance\n\n";
  out += fmt::format("- run: {} (uuid {}), status {}\n", run.id, md_escape(run.uuid),
                     md_escape(run.status));
  out += fmt::format("- recipe: {} (sha256 {})\n", md_escape(run.recipe),
                     md_escape(run.recipe_sha256));
  out += fmt::format("- started {}, ended {}\n", md_escape(run.started),
                     md_escape(run.ended.value_or("")));
  out += fmt::format("- operator: {}\n", md_escape(run.operator_name));
  out += fmt::format("- bench: station {}\n", md_escape(run.station));
  out += fmt::format("- coil controller: {} {} ({})\n", md_escape(run.coil.model),
                     md_escape(run.coil.serial), md_escape(run.coil.firmware));
  out += fmt::format("- magnetometer: {} {} ({})\n", md_escape(run.magnetometer.model),
                     md_escape(run.magnetometer.serial), md_escape(run.magnetometer.firmware));
  out += fmt::format("- software: helmholtz-bench {}; fit {} at {}\n",
                     md_escape(run.software_version), r.fit_id, md_escape(r.fit_created_at));
  return out;
}

}  // namespace

std::string render_text(const Report& r) {
  std::string out = text_parameters(r);
  if (!r.validation) return out + "  (no validation steps in this run)\n";
  out += text_validation(*r.validation);
  if (r.comparison.size() > 1) out += text_comparison(r.comparison);
  return out;
}

std::string render_markdown(const Report& r) {
  std::string out = fmt::format("# Calibration report: sensor {}\n\n", md_escape(r.serial));
  out += fmt::format("**Result: {}** (model `{}`, run {} of {})\n\n",
                     r.validation ? pass_word(r.validation->figures.passed) : "NOT VALIDATED",
                     md_escape(r.model), r.run.id, md_escape(r.run.started));
  out += md_parameters(r);
  out += md_zero_field(r.parameters);
  if (r.validation) out += md_validation(*r.validation);
  if (r.comparison.size() > 1) out += md_comparison(r.comparison);
  return out + md_provenance(r);
}

std::string write_report_files(const Report& r, const std::string& dir) {
  const std::string base =
      dir + "/" + safe_file_name(r.serial) + "/run-" + std::to_string(r.run.id);
  write_file_text(base + ".json", render_json(r).dump(2) + "\n");
  write_file_text(base + ".md", render_markdown(r));
  write_file_text(base + ".html", render_html(r));
  return base;
}

}  // namespace hb::bench
