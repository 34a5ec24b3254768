// The HTML report: one self-contained file with inline SVG plots:
// zero-field session means (paper Fig. 1), output − B0 against input with the fitted lines
// (Fig. 3), the fit residuals, the validation errors against the limit, the serial's history.
#include <algorithm>
#include <cmath>
#include <vector>

#include <fmt/format.h>

#include "hb/bench/report.hpp"

namespace hb::bench {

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

constexpr const char* kAxis[] = {"x", "y", "z"};
constexpr const char* kColour[] = {"#c0392b", "#27ae60", "#2c6fbb"};

struct Series {
  std::string colour;
  std::vector<std::pair<double, double>> points;
  bool line = false;  // join the points
};

// A small scatter/line chart. Ranges are padded so no point sits on the frame.
class Chart {
 public:
  Chart(std::string title, std::string x_label, std::string y_label)
      : title_(std::move(title)), x_label_(std::move(x_label)), y_label_(std::move(y_label)) {}
  void add(Series s) { series_.push_back(std::move(s)); }
  void hline(double y, std::string colour) { hlines_.emplace_back(y, std::move(colour)); }
  // Sessions, vectors and runs are counted: label every whole number instead of quarters.
  Chart& integer_x() {
    integer_x_ = true;
    return *this;
  }

  std::string svg() const {
    double x0 = INFINITY, x1 = -INFINITY, y0 = INFINITY, y1 = -INFINITY;
    for (const auto& s : series_)
      for (const auto& [x, y] : s.points) {
        x0 = std::min(x0, x), x1 = std::max(x1, x), y0 = std::min(y0, y), y1 = std::max(y1, y);
      }
    for (const auto& [y, c] : hlines_) y0 = std::min(y0, y), y1 = std::max(y1, y);
    if (!std::isfinite(x0)) return "";
    if (x1 - x0 < 1e-12) x0 -= 1, x1 += 1;
    if (y1 - y0 < 1e-12) y0 -= 1, y1 += 1;
    const double px = (x1 - x0) * 0.05, py = (y1 - y0) * 0.08;
    x0 -= px, x1 += px, y0 -= py, y1 += py;
    constexpr double W = 420, H = 260, L = 64, R = 12, T = 26, B = 40;
    auto sx = [&](double x) { return L + (x - x0) / (x1 - x0) * (W - L - R); };
    auto sy = [&](double y) { return T + (y1 - y) / (y1 - y0) * (H - T - B); };
    std::string out = fmt::format(
        "<svg xmlns=\"http://www.w3.org/2000/svg\" width=\"{}\" height=\"{}\" viewBox=\"0 0 {} "
        "{}\">"
        "<rect x=\"{}\" y=\"{}\" width=\"{}\" height=\"{}\" fill=\"none\" stroke=\"#888\"/>"
        "<text x=\"{}\" y=\"16\" font-size=\"13\" text-anchor=\"middle\">{}</text>"
        "<text x=\"{}\" y=\"{}\" font-size=\"11\" text-anchor=\"middle\">{}</text>"
        "<text x=\"12\" y=\"{}\" font-size=\"11\" text-anchor=\"middle\" transform=\"rotate(-90 12 "
        "{})\">{}</text>",
        W, H, W, H, L, T, W - L - R, H - T - B, W / 2, esc(title_), (L + W - R) / 2, H - 6,
        esc(x_label_), (T + H - B) / 2, (T + H - B) / 2, esc(y_label_));
    auto x_tick = [&](double xv) {
      out += fmt::format(
          "<text x=\"{:.1f}\" y=\"{:.1f}\" font-size=\"10\" text-anchor=\"middle\">{:.4g}</text>",
          sx(xv), H - B + 14, xv);
    };
    if (integer_x_)
      for (double xv = std::ceil(x0); xv <= x1; xv += std::max(1.0, std::ceil((x1 - x0) / 15)))
        x_tick(xv);
    for (int k = 0; k <= 4; ++k) {
      const double xv = x0 + (x1 - x0) * k / 4, yv = y0 + (y1 - y0) * k / 4;
      if (!integer_x_) x_tick(xv);
      out += fmt::format(
          "<text x=\"{:.1f}\" y=\"{:.1f}\" font-size=\"10\" text-anchor=\"end\">{:.4g}</text>",
          L - 4, sy(yv) + 3, yv);
    }
    for (const auto& [y, c] : hlines_)
      out += fmt::format(
          "<line x1=\"{}\" x2=\"{}\" y1=\"{:.1f}\" y2=\"{:.1f}\" stroke=\"{}\" "
          "stroke-dasharray=\"4 3\"/>",
          L, W - R, sy(y), sy(y), c);
    for (const auto& s : series_) {
      if (s.line && s.points.size() > 1) {
        std::string pts;
        for (const auto& [x, y] : s.points) pts += fmt::format("{:.1f},{:.1f} ", sx(x), sy(y));
        out += fmt::format("<polyline points=\"{}\" fill=\"none\" stroke=\"{}\"/>", pts, s.colour);
      } else {
        for (const auto& [x, y] : s.points)
          out += fmt::format("<circle cx=\"{:.1f}\" cy=\"{:.1f}\" r=\"3\" fill=\"{}\"/>", sx(x),
                             sy(y), s.colour);
      }
    }
    return out + "</svg>";
  }

 private:
  std::string title_, x_label_, y_label_;
  std::vector<Series> series_;
  std::vector<std::pair<double, std::string>> hlines_;
  bool integer_x_ = false;
};

std::string pass_class(bool ok) { return ok ? "pass" : "fail"; }
std::string pass_word(bool ok) { return ok ? "PASS" : "FAIL"; }

std::string v3(const Vec3& a, int digits) {
  return fmt::format("({:.{}f}, {:.{}f}, {:.{}f})", a[0], digits, a[1], digits, a[2], digits);
}

std::string header(const Report& r) {
  const bool validated = r.validation.has_value();
  const bool passed = validated && r.validation->figures.passed;
  return fmt::format(
      "<!DOCTYPE html><html lang=\"en\"><head><meta charset=\"utf-8\"><title>Calibration {}</title>"
      "<style>body{{font-family:sans-serif;max-width:1320px;margin:1em auto;color:#222}}"
      "table{{border-collapse:collapse;margin:.5em 0}}td,th{{border:1px solid #bbb;padding:2px "
      "8px;text-align:right}}"
      ".pass{{color:#1e7b34;font-weight:bold}}.fail{{color:#b00020;font-weight:bold}}svg{{margin:"
      "4px}}</style>"
      "</head><body><h1>Calibration report: sensor {}</h1>"
      "<p class=\"{}\">{}</p><p>model <code>{}</code>, run {} ({}), recipe {}</p>",
      esc(r.serial), esc(r.serial), passed ? "pass" : "fail",
      validated ? pass_word(passed) : "NOT VALIDATED", esc(r.model), r.run.id, esc(r.run.started),
      esc(r.run.recipe));
}

std::string parameters(const FitSummary& p) {
  std::string out =
      "<h2>Parameters (1&sigma;)</h2><table><tr><th>axis</th><th>B0 (nT)</th><th>b (nT)</th>"
      "<th>A<sub>i1</sub></th><th>A<sub>i2</sub></th><th>A<sub>i3</sub></th></tr>";
  for (int i = 0; i < 3; ++i) {
    out +=
        fmt::format("<tr><th>{}</th><td>{:.2f} &plusmn; {:.2f}</td><td>{:.3f} &plusmn; {:.2f}</td>",
                    kAxis[i], p.B0_nT[i], p.B0_sigma_nT[i], p.b_nT[i], p.b_sigma_nT[i]);
    for (int j = 0; j < 3; ++j)
      out += fmt::format("<td>{:.5f} &plusmn; {:.5f}</td>", p.A(i, j), p.A_sigma(i, j));
    out += "</tr>";
  }
  return out + fmt::format("</table><p>cond(A) = {:.4f}</p>", p.cond_A);
}

// Paper Fig. 1: zero-field session means, per axis, with their mean.
std::string zero_field(const FitSummary& p) {
  if (p.session_means_nT.empty()) return "";
  std::string out = "<h2>Zero-field sessions (paper Fig. 1)</h2>";
  for (int i = 0; i < 3; ++i) {
    Chart c(fmt::format("B0 {} per power session", kAxis[i]), "session", "nT");
    c.integer_x();
    Series s{kColour[i], {}, false};
    int k = 1;
    for (const auto& m : p.session_means_nT) s.points.emplace_back(k++, m[i]);
    c.add(s);
    c.hline(p.B0_nT[i], "#555");
    out += c.svg();
  }
  return out;
}

// Paper Fig. 3: W_i − B0_i against B_j for the single-axis steps, with the fitted line, and
// the residuals of that line.
std::string output_against_input(const Report& r) {
  const FitSummary& p = r.parameters;
  if (!p.b_ij_nT) return "";
  std::string lines, residuals;
  for (int j = 0; j < 3; ++j) {
    Chart c(fmt::format("output − B0 vs input on {}", kAxis[j]), fmt::format("B{} (nT)", kAxis[j]),
            "nT");
    Chart res_chart(fmt::format("residuals, input on {}", kAxis[j]),
                    fmt::format("B{} (nT)", kAxis[j]), "nT");
    for (int i = 0; i < 3; ++i) {
      Series pts{kColour[i], {}, false}, fit{kColour[i], {}, true}, res{kColour[i], {}, false};
      for (const auto& s : r.steps) {
        if (s.role != "fit") continue;
        const Vec3& a = s.applied_nT;
        bool single = a[j] != 0.0;
        for (int k = 0; k < 3; ++k) single = single && (k == j || a[k] == 0.0);
        if (!single) continue;
        const double x = a[j], y = s.mean_nT[i] - p.B0_nT[i];
        const double line = (*p.b_ij_nT)(i, j) + p.A(i, j) * x;
        pts.points.emplace_back(x, y);
        fit.points.emplace_back(x, line);
        res.points.emplace_back(x, y - line);
      }
      std::sort(fit.points.begin(), fit.points.end());
      c.add(pts);
      c.add(fit);
      res_chart.add(res);
    }
    res_chart.hline(0.0, "#555");
    lines += c.svg();
    residuals += res_chart.svg();
  }
  return "<h2>Output against input (paper Fig. 3)</h2><p>red x, green y, blue z; lines: the "
         "fit</p>" +
         lines + "<h2>Residuals</h2>" + residuals;
}

std::string validation(const Validation& v) {
  const ValidationFigures& f = v.figures;
  std::string out = fmt::format("<h2>Validation (paper Table 1), limit {:.1f} nT per axis</h2>",
                                f.limit_per_axis_nT);
  Chart c("per-axis error of each vector", "vector", "nT");
  c.integer_x();
  for (int i = 0; i < 3; ++i) {
    Series s{kColour[i], {}, false};
    int k = 1;
    for (const auto& x : v.vectors) s.points.emplace_back(k++, x.error_nT[i]);
    c.add(s);
  }
  c.hline(f.limit_per_axis_nT, "#b00020");
  c.hline(-f.limit_per_axis_nT, "#b00020");
  out += c.svg();
  out +=
      "<table><tr><th>true input (nT)</th><th>corrected (nT)</th><th>error (nT)</th><th>|e| "
      "(nT)</th><th>measured (nT)</th><th></th></tr>";
  for (const auto& x : v.vectors)
    out += fmt::format(
        "<tr><td>{}</td><td>{}</td><td>{}</td><td>{:.1f}</td><td>{}</td><td "
        "class=\"{}\">{}</td></tr>",
        v3(x.true_nT, 0), v3(x.corrected_nT, 1), v3(x.error_nT, 1), x.error_modulus_nT,
        v3(x.measured_nT, 1), pass_class(x.passed), pass_word(x.passed));
  return out + fmt::format(
                   "</table><p>largest per-axis error {:.1f} nT; mean |e| {:.1f} nT; largest |e| "
                   "{:.1f} nT</p>",
                   f.max_axis_error_nT, f.mean_modulus_nT, f.max_modulus_nT);
}

std::string comparison(const std::vector<ModelComparison>& models) {
  std::string out =
      "<h2>Models compared</h2><table><tr><th>model</th><th>largest per-axis error (nT)</th>"
      "<th>mean |e| (nT)</th><th></th></tr>";
  for (const auto& c : models)
    if (c.validation)
      out +=
          fmt::format("<tr><td>{}</td><td>{:.1f}</td><td>{:.1f}</td><td class=\"{}\">{}</td></tr>",
                      esc(c.model), c.validation->max_axis_error_nT, c.validation->mean_modulus_nT,
                      pass_class(c.validation->passed), pass_word(c.validation->passed));
  return out + "</table>";
}

std::string history(const std::vector<HistoryPoint>& points) {
  std::string out = "<h2>History of this serial (drift of B0 and of A)</h2>";
  Chart b0("B0 per run", "run", "nT"), diag("A diagonal per run", "run", "");
  b0.integer_x();
  diag.integer_x();
  for (int i = 0; i < 3; ++i) {
    Series s{kColour[i], {}, true}, d{kColour[i], {}, true};
    for (const auto& h : points) {
      s.points.emplace_back(static_cast<double>(h.run), h.B0_nT[i]);
      d.points.emplace_back(static_cast<double>(h.run), h.A(i, i));
    }
    b0.add(s);
    diag.add(d);
  }
  return out + b0.svg() + diag.svg();
}

std::string provenance(const Report& r) {
  const RunInfo& run = r.run;
  return fmt::format(
      "<h2>Provenance</h2><ul><li>run {} (uuid {}), status {}</li><li>recipe {} (sha256 {})</li>"
      "<li>started {}, ended {}</li><li>operator {}</li><li>coil controller {} {} ({})</li>"
      "<li>magnetometer {} {} ({})</li><li>helmholtz-bench {}</li><li>configuration "
      "<code>{}</code></li></ul>",
      run.id, esc(run.uuid), esc(run.status), esc(run.recipe), esc(run.recipe_sha256),
      esc(run.started), esc(run.ended.value_or("")), esc(run.operator_name), esc(run.coil.model),
      esc(run.coil.serial), esc(run.coil.firmware), esc(run.magnetometer.model),
      esc(run.magnetometer.serial), esc(run.magnetometer.firmware), esc(run.software_version),
      esc(run.config.dump()));
}

}  // namespace

std::string render_html(const Report& r) {
  std::string out =
      header(r) + parameters(r.parameters) + zero_field(r.parameters) + output_against_input(r);
  if (r.validation) out += validation(*r.validation);
  if (r.comparison.size() > 1) out += comparison(r.comparison);
  if (r.history.size() > 1) out += history(r.history);
  return out + provenance(r) + "</body></html>\n";
}

}  // namespace hb::bench
