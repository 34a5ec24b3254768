// The HTML report: one self-contained file, printable (A4, no figure split across pages),
// with the figures drawn by the same code as the PDF certificate's (Cairo, as SVG).
#include <openssl/evp.h>

#include <algorithm>
#include <cmath>
#include <iterator>

#include <fmt/format.h>

#include "figures/report_figures.hpp"
#include "hb/report/report.hpp"
#include "hb/report/verdict.hpp"
#include "numbers.hpp"
#include "wording.hpp"

namespace hb::report {

std::string html_escape(const std::string& s) {
  std::string out;
  for (char c : s) {
    switch (c) {
      case '<':
        out += "&lt;";
        break;
      case '>':
        out += "&gt;";
        break;
      case '&':
        out += "&amp;";
        break;
      case '"':
        out += "&quot;";
        break;
      case '\'':
        out += "&#39;";
        break;
      default:
        out += c;
    }
  }
  return out;
}

namespace {

std::string esc(const std::string& s) { return html_escape(s); }

// Appends `data` in base64: a figure's SVG is encoded straight into the page, not copied.
void append_base64(std::string& out, const std::string& data) {
  const std::size_t at = out.size();
  out.resize(at + 4 * ((data.size() + 2) / 3) + 1);
  const int n = EVP_EncodeBlock(reinterpret_cast<unsigned char*>(out.data() + at),
                                reinterpret_cast<const unsigned char*>(data.data()),
                                static_cast<int>(data.size()));
  out.resize(at + static_cast<std::size_t>(n));
}

// The decision's word and its CSS class ("pass", "conditional_pass", ...).
std::string word(analysis::Decision d) { return std::string(verdict_word(decision_verdict(d))); }
std::string css(analysis::Decision d) { return analysis::to_string(d); }

using numbers::num;
using numbers::vec;

std::string verdict(const Report& r) {
  return r.validation ? word(r.validation->figures.decision)
                      : std::string(verdict_word(Verdict::not_validated));
}

std::string title(const Report& r) { return wording::title(r); }

// A table of wording's, every cell escaped; the first row is the header.
std::string html_table(const wording::Table& rows, const char* cls = "keep") {
  if (rows.empty()) return "";
  std::string out = fmt::format("<table class=\"{}\">", cls);
  for (std::size_t r = 0; r < rows.size(); ++r) {
    out += "<tr>";
    for (std::size_t c = 0; c < rows[r].size(); ++c) {
      const char* tag = r == 0 || c == 0 ? "th" : "td";
      out += fmt::format("<{}>{}</{}>", tag, esc(rows[r][c]), tag);
    }
    out += "</tr>";
  }
  return out + "</table>";
}

// On screen and on every printed page of a simulated run's report (a fixed element repeats
// on each page in print), and as the first thing the page says.
std::string simulated_mark(const Report& r) {
  if (!r.simulated) return "";
  return fmt::format(
      "<div class=\"simulated-mark\" aria-hidden=\"true\">{}</div>"
      "<p class=\"simulated\">{}</p>",
      wording::kSimulated, esc(wording::simulated_notice()));
}

// A draft's or a superseded certificate's word, on screen and on every printed page, and its
// notice first under the title's header.
std::string status_mark(const Report& r) {
  const std::string mark = wording::status_mark(r);
  const std::string notice = wording::status_notice(r);
  std::string out;
  if (!mark.empty())
    out += fmt::format("<div class=\"status-mark\" aria-hidden=\"true\">{}</div>", esc(mark));
  if (!notice.empty()) out += fmt::format("<p class=\"status\">{}</p>", esc(notice));
  return out;
}

const char* kStyle = R"css(
body{font-family:"DejaVu Sans",sans-serif;max-width:1500px;margin:1em auto;padding:0 2em;color:#222;
  font-size:10pt}
h1{font-size:16pt;margin:.2em 0}h2{font-size:12pt;margin:1.2em 0 .4em;border-bottom:1px solid #ccc}
table{border-collapse:collapse;margin:.4em 0}td,th{border:1px solid #bbb;padding:2px 6px;text-align:right}
td{white-space:nowrap}
th{background:#f2f2f2}tr>th:first-child{text-align:left}table.facts td,table.facts th{text-align:left}table.facts th{width:14em}
table.facts td{white-space:normal}
.banner{font-size:30pt;font-weight:bold;text-align:center;padding:.15em;margin:.4em 0;color:#fff;
  border-radius:4px;-webkit-print-color-adjust:exact;print-color-adjust:exact}
.banner.pass{background:#1e7b34}.banner.fail{background:#b00020}.banner.none{background:#666}
td.pass{color:#1e7b34;font-weight:bold}td.fail{color:#b00020;font-weight:bold}
td.conditional_pass,td.conditional_fail{color:#a15c00;font-weight:bold}
.banner.conditional_pass,.banner.conditional_fail{background:#a15c00}
header{display:flex;justify-content:space-between;align-items:flex-start;gap:1em}
header .lab{font-size:9pt}header .number{text-align:right}
.figures{display:flex;flex-wrap:wrap;gap:16px}
figure{margin:0;width:calc((100% - 32px) / 3);break-inside:avoid}figure img{width:100%;height:auto}
figure.wide{width:calc((100% - 16px) * 2 / 3)}
figcaption{font-size:9pt;color:#444}
p.simulated{font-size:12pt;font-weight:bold;color:#b00020;border:2px solid #b00020;padding:.3em .6em}
.simulated-mark{position:fixed;top:40%;left:0;right:0;text-align:center;font-size:96pt;
  font-weight:bold;color:rgba(176,0,32,.10);transform:rotate(-30deg);pointer-events:none;z-index:1}
p.status{font-size:12pt;font-weight:bold;color:#a15c00;border:2px solid #a15c00;padding:.3em .6em}
.status-mark{position:fixed;top:18%;left:0;right:0;text-align:center;font-size:110pt;
  font-weight:bold;color:rgba(161,92,0,.13);transform:rotate(-30deg);pointer-events:none;z-index:1}
.signatures{display:flex;gap:12mm;margin-top:2em}.signatures div{flex:1;border-top:1px solid #222;
  padding-top:2px;font-size:9pt}
.note{font-size:8pt;color:#555}
@page{size:A4;margin:14mm}
@media print{body{margin:0;padding:0;max-width:none}h2{break-after:avoid}
  figure,table,.keep{break-inside:avoid}td{white-space:normal}
  figure{width:60mm}figure img{width:60mm;height:40mm}figure.wide{width:92mm}
  figure.wide img{width:92mm;height:55mm}figcaption{font-size:8pt}}
)css";

std::string header(const Report& r) {
  const analysis::StationProfile& st = r.station;
  std::string lab;
  if (!st.lab.name.empty()) lab += "<strong>" + esc(st.lab.name) + "</strong><br>";
  if (!st.lab.address.empty()) lab += esc(st.lab.address) + "<br>";
  if (!st.lab.accreditation_id.empty()) lab += "Accreditation " + esc(st.lab.accreditation_id);
  const std::string number = r.certificate ? "<div class=\"number\">Certificate No.<br><strong>" +
                                                 esc(r.certificate->number) + "</strong></div>"
                                           : "";
  const std::string v = verdict(r);
  const std::string cls = !r.validation ? "none" : css(r.validation->figures.decision);
  return fmt::format(
      "<!DOCTYPE html><html lang=\"en\"><head><meta charset=\"utf-8\"><title>{} {}</title>"
      "<style>{}</style></head><body>{}<header><div class=\"lab\">{}</div>{}</header>"
      "<h1>{}: sensor {}</h1><div class=\"banner {}\">{}</div>",
      esc(title(r)), esc(r.serial), kStyle, simulated_mark(r) + status_mark(r), lab, number,
      esc(title(r)), esc(r.serial), cls, v);
}

std::string facts(const Report& r) {
  std::string out = "<table class=\"facts keep\">";
  for (const auto& row : wording::certificate_rows(r))
    out += "<tr><th>" + esc(row.label) + "</th><td>" + esc(row.value) + "</td></tr>";
  return out + "</table>";
}

std::string parameters(const Report& r) {
  const analysis::FitSummary& p = r.parameters;
  std::string out = "<h2>Results</h2>" + html_table(wording::results_table(r));
  const std::string coverage = wording::coverage_text(p);
  out += "<p class=\"note\">" +
         esc(coverage.empty() ? "cond(A) = " + num(p.cond_A, 4) + "." : coverage) + "</p>";
  if (const auto cross = wording::cross_terms_table(r); !cross.empty())
    out +=
        "<h3>Cross terms b<sub>ij</sub></h3><p class=\"note\">The shift of output i while axis "
        "j carries a field; b<sub>i</sub> is their sum over j.</p>" +
        html_table(cross);
  if (const auto rep = wording::repeatability_text(p); !rep.empty())
    out += "<p>" + esc(rep) + "</p>";
  if (const auto d = wording::decomposition_table(r); !d.empty())
    out += "<h3>A as scale, non-orthogonality and misalignment</h3>" + html_table(d);
  if (const auto u = wording::reading_uncertainty_text(r); !u.empty())
    out += "<h3>Uncertainty of a corrected reading</h3><p>" + esc(u) + "</p>";
  return out;
}

std::string validation(const Report& r) {
  const analysis::Validation& v = *r.validation;
  std::string out = fmt::format(
      "<h2>Validation (paper Table 1), limit {:g} nT per axis</h2><table class=\"keep\"><tr>"
      "<th>applied (nT)</th><th>corrected (nT)</th><th>error (nT)</th><th>U (nT)</th>"
      "<th>|e| (nT)</th><th>measured (nT)</th><th>decision</th></tr>",
      v.figures.limit_per_axis_nT);
  for (const auto& x : v.vectors) {
    const analysis::Decision d = x.decision.value_or(analysis::Decision::fail);
    out += fmt::format(
        "<tr><td>{}</td><td>{}</td><td>{}</td><td>{}</td><td>{}</td><td>{}</td><td "
        "class=\"{}\">{}</td></tr>",
        wording::applied_text(x), vec(x.corrected_nT, 1), vec(x.error_nT, 1),
        x.U_nT ? vec(*x.U_nT, 1) : std::string("n/d"), num(x.error_modulus_nT, 1),
        vec(x.measured_nT, 1), css(d), word(d));
  }
  out +=
      fmt::format("</table><p>Largest per-axis error {} nT; mean |e| {} nT; largest |e| {} nT.</p>",
                  num(v.figures.max_axis_error_nT, 1), num(v.figures.mean_modulus_nT, 1),
                  num(v.figures.max_modulus_nT, 1));
  return out + "<p><strong>" + esc(conformity_statement(r)) + "</strong></p><p class=\"note\">" +
         esc(decision_rule_text(r)) + "</p>";
}

std::string diagnostics(const analysis::FitSummary& p) {
  if (p.diagnostics.empty()) return "";
  std::string out = "<h2>Diagnostics</h2><ul>";
  for (const auto& d : p.diagnostics) out += "<li>" + esc(wording::diagnostic_text(d)) + "</li>";
  return out + "</ul>";
}

std::string comparison(const Report& r) {
  return "<h2>Models compared</h2>" + html_table(wording::comparison_table(r)) +
         "<p class=\"note\">" + esc(wording::model_comparison_text(r)) + "</p>";
}

// The figures are most of the page (their SVG in base64): appended to it in place.
void append_figures(std::string& out, const Report& r) {
  const auto figs = figures::report_figures(r);
  if (figs.empty()) return;
  out += "<h2>Figures</h2><div class=\"figures\">";
  for (const auto& f : figs) {
    const bool wide = f.group == "validation";
    const double w = wide ? 260.0 : 170.0, h = wide ? 156.0 : 113.0;
    fmt::format_to(
        std::back_inserter(out),
        "<figure class=\"{}\" id=\"{}\"><img alt=\"{}\" src=\"data:image/svg+xml;base64,",
        wide ? "wide" : "", esc(f.id), esc(f.plot.title));
    append_base64(out, figures::to_svg(f.plot, w, h));
    fmt::format_to(std::back_inserter(out), "\"><figcaption>{}</figcaption></figure>",
                   esc(f.caption));
  }
  out += "</div>";
}

std::string history(const Report& r) {
  if (r.history.empty()) return "";
  std::string out = fmt::format(
      "<h2>History of this serial</h2><p>Its last {} calibrations with model {}; drift: the "
      "change from the calibration before, in units of the uncertainty of that change "
      "(√(U²<sub>before</sub> + U²)), largest over the axes.</p><table class=\"keep\"><tr>"
      "<th>run</th><th>started</th><th>certificate</th><th>verdict</th><th>drift B0</th>"
      "<th>drift b</th><th>drift A</th></tr>",
      r.history.size(), esc(r.model));
  for (const auto& h : r.history) {
    auto drift = [](const auto& m) { return num(m.cwiseAbs().maxCoeff(), 2); };
    out += fmt::format(
        "<tr><td>{}</td><td>{}</td><td>{}</td><td>{}</td><td>{}</td><td>{}</td><td>{}</td></tr>",
        h.run, esc(h.started), esc(h.certificate.value_or("-")),
        h.decision ? word(*h.decision) : std::string("-"),
        h.drift_in_U ? drift(h.drift_in_U->B0_nT) : "-",
        h.drift_in_U ? drift(h.drift_in_U->b_nT) : "-",
        h.drift_in_U ? drift(h.drift_in_U->A) : "-");
  }
  return out + "</table>";
}

std::string signatures(const Report& r) {
  if (!r.certificate) return "";
  return fmt::format(
      "<div class=\"signatures keep\"><div>Performed by: {}<br>date, signature</div><div>"
      "Approved by:<br>date, signature</div></div><p class=\"note\">This certificate may be "
      "reproduced only in full. The results relate only to the item calibrated.</p>",
      esc(r.run.operator_name));
}

std::string provenance(const Report& r) {
  const RunInfo& run = r.run;
  return fmt::format(
      "<h2>Provenance</h2><ul class=\"note\"><li>run {} (uuid {}), status {}, started {}, ended "
      "{}</li><li>fit {} at {}</li><li>configuration <code>{}</code></li></ul>",
      run.id, esc(run.uuid), esc(common::to_string(run.status)), esc(run.started),
      esc(run.ended.value_or("")), r.fit_id, esc(r.fit_created_at), esc(run.config.dump()));
}

}  // namespace

std::string render_html(const Report& r) {
  std::string out;
  // A paper run's page is about 0.8 MB: one buffer, grown rarely.
  out.reserve(std::size_t{1} << 20);
  out += header(r);
  out += facts(r);
  out += parameters(r);
  if (r.validation) out += validation(r);
  out += diagnostics(r.parameters);
  if (r.comparison.size() > 1) out += comparison(r);
  append_figures(out, r);
  out += history(r);
  out += signatures(r);
  out += provenance(r);
  out += "</body></html>\n";
  return out;
}

}  // namespace hb::report
