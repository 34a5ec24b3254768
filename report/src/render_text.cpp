// The report as text: the terminal's Table-1 layout, and Markdown.
#include <algorithm>
#include <cmath>
#include <limits>
#include <vector>

#include <fmt/format.h>

#include "hb/common/text.hpp"
#include "hb/report/report.hpp"
#include "hb/report/verdict.hpp"
#include "numbers.hpp"
#include "wording.hpp"

namespace hb::report {

namespace {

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

using numbers::num;
std::string vec1(const Vec3& v) { return numbers::vec(v, 1); }
std::string vec0(const Vec3& v) { return numbers::vec(v, 0); }
using numbers::vec;
std::string decision_word(const std::optional<analysis::Decision>& d) {
  return d ? std::string(verdict_word(decision_verdict(*d))) : "-";
}

std::string dof_text(double v) {
  // Infinite degrees of freedom (a term known exactly) are written as the GUM writes them.
  return std::isinf(v) ? "∞" : (std::isfinite(v) ? fmt::format("{:.0f}", v) : "n/d");
}

// A paragraph of the terminal's layout: two spaces in, its continuation lines four.
std::string para(const std::string& text, std::size_t width) {
  return common::wrap_text(text, width, "  ", "    ");
}

// The estimator, the repeatability and the noise: what every uncertainty rests on.
std::vector<std::string> basis_lines(const analysis::FitSummary& p) {
  std::vector<std::string> out;
  if (p.estimator)
    out.push_back(fmt::format(
        "estimator {} (intercepts referenced to {})", calib::to_string(*p.estimator),
        p.estimator == calib::Estimator::paper ? "B0, as the paper does"
                                               : "the zero-field mean of their own power "
                                                 "session"));
  if (p.repeatability) {
    const auto& r = *p.repeatability;
    out.push_back(r.sd_nT ? fmt::format("power-up repeatability {} nT (1σ, {}, {} dof)",
                                        vec(*r.sd_nT, 2), r.source, r.dof ? dof_text(*r.dof) : "∞")
                          : "power-up repeatability not determined (one zero-field session)");
  }
  if (p.noise)
    out.push_back(fmt::format("sample noise {} nT (1σ, pooled over {:.0f} dof)",
                              vec(p.noise->sample_sd_nT, 2), p.noise->dof));
  if (p.noise && p.noise->character && p.noise->character->sessions > 0) {
    const auto& c = *p.noise->character;
    std::string allan;
    for (const auto& a : c.allan)
      if (a.tau_s >= 0.99 && (allan.empty() || a.tau_s >= 9.9))
        allan += fmt::format("{}{:g} s: {}", allan.empty() ? "" : "; ", a.tau_s, vec(a.adev_nT, 2));
    out.push_back(fmt::format(
        "zero-field noise {} nT/√Hz (white), drift {} nT/min within a session; Allan "
        "deviation {} nT",
        vec(c.white_nT_per_rtHz, 2), vec(c.drift_nT_per_min, 2), allan.empty() ? "-" : allan));
  }
  return out;
}

std::string text_parameters(const Report& r, std::size_t width) {
  const analysis::FitSummary& p = r.parameters;
  std::string out = fmt::format("Calibration of {} (model {}):\n", r.serial, r.model);
  out += fmt::format("  B0 = {} nT\n", vec1(p.B0_nT));
  out += fmt::format("  b  = ({:.4f}, {:.4f}, {:.4f}) nT\n", p.b_nT[0], p.b_nT[1], p.b_nT[2]);
  out += "  A  =";
  for (int i = 0; i < 3; ++i)
    out += fmt::format("{}| {:8.4f} {:8.4f} {:8.4f} |\n", i == 0 ? " " : "       ", p.A(i, 0),
                       p.A(i, 1), p.A(i, 2));
  if (p.expanded) {
    const auto& U = *p.expanded;
    out += para(fmt::format("U (95 %): B0 {} nT, b {} nT, A up to {}", vec(U.B0_nT, 2),
                            vec(U.b_nT, 2), num(U.A.maxCoeff(), 5)),
                width);
  }
  if (p.decomposition) {
    const auto& d = *p.decomposition;
    out +=
        para(fmt::format("scale {}, non-orthogonality {} deg, misalignment {} deg", vec(d.scale, 5),
                         vec(d.non_orthogonality_deg, 3), vec(d.misalignment_deg, 3)),
             width);
  }
  for (const auto& line : basis_lines(p)) out += para(line, width);
  return out;
}

std::string text_diagnostics(const std::vector<analysis::Diagnostic>& diagnostics,
                             std::size_t width) {
  if (diagnostics.empty()) return "";
  std::string out = "\nDiagnostics:\n";
  for (const auto& d : diagnostics) out += para(wording::diagnostic_text(d), width);
  return out;
}

std::string kind_text(const analysis::Validation& v) {
  const std::string kind = analysis::overall_kind(v);
  return kind.empty() ? "" : ", " + kind;
}

// The vectors of paper Table 1, numbered in the order measured. At 80 columns the errors and
// verdicts come first and the vectors they are made of in a second block below.
std::string text_validation(const analysis::Validation& v, std::size_t width) {
  const analysis::ValidationFigures& f = v.figures;
  std::string out = "\n" + common::wrap_text(fmt::format("Validation (Table 1), limit {:.1f} nT "
                                                         "per axis{}:",
                                                         f.limit_per_axis_nT, kind_text(v)),
                                             width, "", "  ");
  const std::vector<common::TextColumn> columns = {
      {"#", true},
      {"true input (nT)"},
      {"|e| (nT)", true},
      // Room for the longest verdict, so the layout is the same whatever the vectors' verdicts.
      {"decision", false, false, kVerdictWidth},
      {"corrected (nT)"},
      {"U95 (nT)"},
      {"measured (nT)"},
  };
  std::vector<std::vector<std::string>> rows;
  for (std::size_t i = 0; i < v.vectors.size(); ++i) {
    const auto& x = v.vectors[i];
    rows.push_back({std::to_string(i + 1), vec0(x.true_nT),
                    fmt::format("{:.1f}", x.error_modulus_nT), decision_word(x.decision),
                    vec1(x.corrected_nT), x.U_nT ? vec1(*x.U_nT) : std::string("n/d"),
                    vec1(x.measured_nT)});
  }
  out += common::format_table(columns, rows, width, "  ");
  const Vec3 rms = analysis::rms_error_nT(v);
  out += para(fmt::format("max per-axis error {:.1f} nT, mean |e| {:.1f} nT, max |e| {:.1f} nT, "
                          "rms error {} nT: {}",
                          f.max_axis_error_nT, f.mean_modulus_nT, f.max_modulus_nT, vec1(rms),
                          decision_word(f.decision)),
              width);
  out += para(
      fmt::format("decision {} under {}", decision_word(f.decision), analysis::describe(f.rule)),
      width);
  return out;
}

std::string text_comparison(const Report& r, std::size_t width) {
  // wording's table, laid out for the width: the model may shorten, the result keeps room
  // for the longest verdict.
  const wording::Table table = wording::comparison_table(r);
  std::vector<common::TextColumn> columns;
  for (std::size_t i = 0; i < table.front().size(); ++i)
    columns.push_back({table.front()[i], i > 0 && i + 1 < table.front().size()});
  columns.front().may_shorten = true;
  columns.back().min_width = kVerdictWidth;
  const std::vector<std::vector<std::string>> rows(table.begin() + 1, table.end());
  return "\nModels compared:\n" + common::format_table(columns, rows, width, "  ") +
         para(wording::model_comparison_text(r), width);
}

// A table of wording's, every cell escaped.
std::string md_table(const wording::Table& rows) {
  if (rows.empty()) return "";
  std::string out;
  for (std::size_t r = 0; r < rows.size(); ++r) {
    out += "|";
    for (const auto& cell : rows[r]) out += " " + md_escape(cell) + " |";
    out += "\n";
    if (r == 0) {
      out += "|";
      for (std::size_t c = 0; c < rows[r].size(); ++c) out += "---|";
      out += "\n";
    }
  }
  return out;
}

std::string md_parameters(const Report& r) {
  const analysis::FitSummary& p = r.parameters;
  std::string out = "## Results\n\n" + md_table(wording::results_table(r));
  const std::string coverage = wording::coverage_text(p);
  out += "\n" +
         md_escape(coverage.empty() ? fmt::format("cond(A) = {}.", num(p.cond_A, 4)) : coverage) +
         "\n";
  if (const auto cross = wording::cross_terms_table(r); !cross.empty())
    out +=
        "\n### Cross terms b_ij\n\nThe shift of output i while axis j carries a field; b_i is "
        "their sum over j.\n\n" +
        md_table(cross);
  if (const auto rep = wording::repeatability_text(p); !rep.empty())
    out += "\n" + md_escape(rep) + "\n";
  return out;
}

std::string md_decomposition(const Report& r) {
  const auto table = wording::decomposition_table(r);
  if (table.empty()) return "";
  return "\n## A as scale, non-orthogonality and misalignment\n\n"
         "A = diag(scale) · N, N's rows the unit sensing directions in the coil frame. "
         "Non-orthogonality is 90° minus the angle between the sensing directions of the pair; "
         "misalignment is the rotation (about x, y, z) from the coil frame to the sensor "
         "frame.\n\n" +
         md_table(table);
}

std::string md_reading_uncertainty(const Report& r) {
  const std::string text = wording::reading_uncertainty_text(r);
  return text.empty() ? "" : "\n## Uncertainty of a corrected reading\n\n" + md_escape(text) + "\n";
}

// Each source's share of the 1σ: the square root of its variance on the parameter.
std::string md_budget(const analysis::FitSummary& p) {
  if (p.budget.empty()) return "";
  std::string out = "\n## Uncertainty budget\n\n";
  for (const auto& line : basis_lines(p)) out += "- " + md_escape(line) + "\n";
  out +=
      "\nStandard uncertainty (1σ) each source contributes, largest over the three axes "
      "(n/d: the source bears on it but cannot be evaluated):\n\n| source | type | dof | B0 (nT) | "
      "b (nT) | A diagonal | A off-diagonal |\n|---|---|---|---|---|---|---|\n";
  constexpr double kNotDetermined = std::numeric_limits<double>::quiet_NaN();
  auto undetermined = [](const analysis::BudgetSource& b, int p) {
    return std::find(b.undetermined.begin(), b.undetermined.end(), p) != b.undetermined.end();
  };
  // The largest 1σ over parameters `indices` (calib/uncertainty.hpp's order).
  auto largest = [&](const analysis::BudgetSource& b, std::initializer_list<int> indices) {
    double m = 0.0;
    for (int p : indices) {
      if (undetermined(b, p)) return kNotDetermined;
      m = std::max(m, std::sqrt(std::max(0.0, b.covariance(p, p))));
    }
    return m;
  };
  // The largest 1σ of a row sum b_i = Σ_j b_ij.
  auto largest_b = [&](const analysis::BudgetSource& b) {
    double m = 0.0;
    for (int i = 0; i < 3; ++i) {
      const int first = 3 + 3 * i;
      if (undetermined(b, first) || undetermined(b, first + 1) || undetermined(b, first + 2))
        return kNotDetermined;
      m = std::max(m, std::sqrt(std::max(0.0, b.covariance.block<3, 3>(first, first).sum())));
    }
    return m;
  };
  for (const auto& b : p.budget)
    out += fmt::format("| {} | {} | {} | {} | {} | {} | {} |\n", md_escape(b.source), b.type,
                       b.dof ? dof_text(*b.dof) : "∞", num(largest(b, {0, 1, 2}), 3),
                       num(largest_b(b), 3), num(largest(b, {12, 16, 20}), 6),
                       num(largest(b, {13, 14, 15, 17, 18, 19}), 6));
  return out;
}

std::string md_diagnostics(const std::vector<analysis::Diagnostic>& diagnostics) {
  if (diagnostics.empty()) return "";
  std::string out = "\n## Diagnostics\n\n";
  for (const auto& d : diagnostics) out += "- " + md_escape(wording::diagnostic_text(d)) + "\n";
  return out;
}

std::string md_zero_field(const analysis::FitSummary& p) {
  if (p.session_means_nT.empty()) return "";
  std::string out =
      "\n## Zero-field sessions (paper Fig. 1)\n\n| session | x (nT) | y (nT) | z (nT) "
      "|\n|---|---|---|---|\n";
  int k = 1;
  for (const auto& m : p.session_means_nT)
    out += fmt::format("| {} | {:.2f} | {:.2f} | {:.2f} |\n", k++, m[0], m[1], m[2]);
  out += fmt::format("| spread (sd) | {} | {} | {} |\n", num(p.session_spread_sd_nT[0], 2),
                     num(p.session_spread_sd_nT[1], 2), num(p.session_spread_sd_nT[2], 2));
  return out;
}

std::string md_validation(const analysis::Validation& v) {
  const analysis::ValidationFigures& f = v.figures;
  std::string out = fmt::format("\n## Validation (paper Table 1), limit {:.1f} nT per axis{}\n\n",
                                f.limit_per_axis_nT, kind_text(v));
  const std::string kind = analysis::overall_kind(v);
  if (kind == "after a fresh power-up")
    out +=
        "The vectors were measured after a power cycle the calibration did not see: their "
        "errors are what a user meets at a new power-up.\n\n";
  else if (kind == "in-session")
    out +=
        "The vectors were measured in a power session the calibration used: their errors leave "
        "out most of the power-up repeatability a user meets (their U does not).\n\n";
  out +=
      "| true input (nT) | corrected (nT) | error (nT) | error modulus (nT) | measured (nT) | "
      "U95 (nT) | decision |\n|---|---|---|---|---|---|---|\n";
  for (const auto& x : v.vectors)
    out +=
        fmt::format("| {} | {} | {} | {:.1f} | {} | {} | {} |\n", wording::applied_text(x),
                    vec1(x.corrected_nT), vec1(x.error_nT), x.error_modulus_nT, vec1(x.measured_nT),
                    x.U_nT ? vec1(*x.U_nT) : std::string("n/d"), decision_word(x.decision));
  out += fmt::format(
      "\nLargest per-axis error {:.1f} nT; mean error modulus {:.1f} nT; largest {:.1f} nT; rms "
      "error {} nT.\n",
      f.max_axis_error_nT, f.mean_modulus_nT, f.max_modulus_nT, vec1(analysis::rms_error_nT(v)));
  out += fmt::format("\nDecision: **{}**. Rule: {}.\n", decision_word(f.decision),
                     analysis::describe(f.rule));
  return out;
}

std::string md_comparison(const Report& r) {
  return "\n## Models compared\n\n" + md_table(wording::comparison_table(r)) + "\n" +
         md_escape(wording::model_comparison_text(r)) + "\n";
}

std::string md_certificate(const Report& r) {
  std::string out = r.certificate ? fmt::format("**Calibration certificate No. {}**\n\n",
                                                md_escape(r.certificate->number))
                                  : "";
  out += "| | |\n|---|---|\n";
  for (const auto& row : wording::certificate_rows(r))
    out += "| " + md_escape(row.label) + " | " + md_escape(row.value) + " |\n";
  return out + "\n";
}

std::string md_conformity(const Report& r) {
  if (!r.validation) return "";
  return "\n**" + md_escape(conformity_statement(r)) + "**\n\n" + md_escape(decision_rule_text(r)) +
         "\n";
}

std::string md_history(const Report& r) {
  if (r.history.empty()) return "";
  std::string out = fmt::format(
      "\n## History of this serial\n\nIts last {} calibrations with model `{}`. Drift: the change "
      "from the calibration before in units of √(U²before + U²), the largest over the axes.\n\n"
      "| run | started | certificate | verdict | drift B0 | drift b | drift A |\n"
      "|---|---|---|---|---|---|---|\n",
      r.history.size(), md_escape(r.model));
  for (const auto& h : r.history) {
    auto drift = [](const auto& m) { return num(m.cwiseAbs().maxCoeff(), 2); };
    out += fmt::format("| {} | {} | {} | {} | {} | {} | {} |\n", h.run, md_escape(h.started),
                       md_escape(h.certificate.value_or("-")), decision_word(h.decision),
                       h.drift_in_U ? drift(h.drift_in_U->B0_nT) : "-",
                       h.drift_in_U ? drift(h.drift_in_U->b_nT) : "-",
                       h.drift_in_U ? drift(h.drift_in_U->A) : "-");
  }
  return out;
}

std::string md_provenance(const Report& r) {
  const RunInfo& run = r.run;
  std::string out = "\n## Provenance\n\n";
  out += fmt::format("- run: {} (uuid {}), status {}\n", run.id, md_escape(run.uuid),
                     md_escape(common::to_string(run.status)));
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

std::string render_text(const Report& r, std::size_t width) {
  std::string out = r.simulated ? wording::simulated_notice() + "\n\n" : "";
  if (const std::string notice = wording::status_notice(r); !notice.empty()) out += notice + "\n\n";
  out += text_parameters(r, width);
  if (!r.validation)
    return out + "  (no validation steps in this run)\n" +
           text_diagnostics(r.parameters.diagnostics, width);
  out += text_validation(*r.validation, width);
  if (r.comparison.size() > 1) out += text_comparison(r, width);
  return out + text_diagnostics(r.parameters.diagnostics, width);
}

std::string render_markdown(const Report& r) {
  std::string out =
      fmt::format("# {}: sensor {}\n\n", md_escape(wording::title(r)), md_escape(r.serial));
  if (r.simulated) out += "> **" + md_escape(wording::simulated_notice()) + "**\n\n";
  if (const std::string notice = wording::status_notice(r); !notice.empty())
    out += "> **" + md_escape(notice) + "**\n\n";
  out += fmt::format("**Result: {}** (model `{}`, run {} of {})\n\n",
                     r.validation ? decision_word(r.validation->figures.decision)
                                  : std::string(verdict_word(Verdict::not_validated)),
                     md_escape(r.model), r.run.id, md_escape(r.run.started));
  out += md_certificate(r);
  out += md_parameters(r);
  out += md_decomposition(r);
  out += md_reading_uncertainty(r);
  out += md_budget(r.parameters);
  out += md_zero_field(r.parameters);
  if (r.validation) out += md_validation(*r.validation) + md_conformity(r);
  if (r.comparison.size() > 1) out += md_comparison(r);
  out += md_diagnostics(r.parameters.diagnostics);
  return out + md_history(r) + md_provenance(r);
}

}  // namespace hb::report
