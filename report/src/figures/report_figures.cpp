#include "report_figures.hpp"

#include <algorithm>
#include <map>
#include <utility>

#include <fmt/format.h>

namespace hb::report::figures {

namespace {

constexpr const char* kAxis[] = {"x", "y", "z"};

std::string u_name(const analysis::FitSummary& f) { return f.expanded ? "±U (95 %)" : "±2σ"; }

bool single_axis(const Vec3& a, int j) {
  if (a[j] == 0.0) return false;
  for (int k = 0; k < 3; ++k)
    if (k != j && a[k] != 0.0) return false;
  return true;
}

void zero_field(const Report& r, std::vector<Figure>& out) {
  const analysis::FitSummary& p = r.parameters;
  if (p.session_means_nT.empty() || r.model == "affine") return;
  const auto u = analysis::expanded_or_2sigma(p);
  const double n = static_cast<double>(p.session_means_nT.size());
  for (int i = 0; i < 3; ++i) {
    Plot plot;
    plot.title = fmt::format("B0 {}: zero-field session means", kAxis[i]);
    plot.x = {"power session", true};
    plot.y = {fmt::format("W_{} (nT)", kAxis[i]), false};
    Series band{fmt::format("B0 {}", u_name(p)),
                kGrey,
                Series::Style::band,
                {0.5, n + 0.5},
                {p.B0_nT[i], p.B0_nT[i]},
                {u.B0_nT[i], u.B0_nT[i]}};
    Series means{"session mean",
                 kAxisColours[static_cast<std::size_t>(i)],
                 Series::Style::points,
                 {},
                 {},
                 {}};
    for (std::size_t k = 0; k < p.session_means_nT.size(); ++k) {
      means.x.push_back(static_cast<double>(k + 1));
      means.y.push_back(p.session_means_nT[k][i]);
    }
    plot.series = {band, means};
    out.push_back({fmt::format("zero-field-{}", kAxis[i]), "zero-field",
                   fmt::format("Zero-field output of axis {} in each power session (paper Fig. 1), "
                               "with B0 and its {} band.",
                               kAxis[i], u_name(p)),
                   plot});
  }
}

}  // namespace

std::function<Vec3(const StepPoint&)> line_reference(const Report& r) {
  const analysis::FitSummary& p = r.parameters;
  const Vec3 B0 = p.B0_nT;
  if (p.estimator != calib::Estimator::session_referenced)
    return [B0](const StepPoint&) { return B0; };
  // The zero-field mean of each power session, its dwells weighted by their sample counts,
  // as the estimator forms it.
  std::map<int, std::pair<Vec3, double>> sums;
  for (const auto& s : r.steps) {
    if (s.role != "zero_field" || !s.power_session || s.n == 0) continue;
    auto& [sum, n] = sums.try_emplace(*s.power_session, Vec3::Zero(), 0.0).first->second;
    sum += static_cast<double>(s.n) * s.mean_nT;
    n += static_cast<double>(s.n);
  }
  std::map<int, Vec3> means;
  for (const auto& [session, sum_n] : sums) means[session] = sum_n.first / sum_n.second;
  return [B0, means](const StepPoint& s) {
    if (!s.power_session) return B0;
    const auto it = means.find(*s.power_session);
    return it == means.end() ? B0 : it->second;
  };
}

namespace {

void output_and_residuals(const Report& r, std::vector<Figure>& out) {
  const analysis::FitSummary& p = r.parameters;
  if (!p.b_ij_nT) return;
  const auto reference = line_reference(r);
  const bool referenced = p.estimator == calib::Estimator::session_referenced;
  std::vector<Figure> residuals;
  for (int j = 0; j < 3; ++j) {
    Plot lines, res;
    // What the output is measured from is the y axis's label: the title stays short enough
    // for a third of a page.
    lines.title = fmt::format("output against input on {}", kAxis[j]);
    lines.x = res.x = {fmt::format("applied B_{} (nT)", kAxis[j]), false};
    lines.y = {referenced ? "W_i − zero-field mean (nT)" : "W_i − B0_i (nT)", false};
    res.title = fmt::format("residuals of the lines, input on {}", kAxis[j]);
    res.y = {"residual (nT)", false};
    for (int i = 0; i < 3; ++i) {
      const auto colour = kAxisColours[static_cast<std::size_t>(i)];
      Series pts{fmt::format("W_{}", kAxis[i]), colour, Series::Style::points, {}, {}, {}};
      Series fit{"", colour, Series::Style::line, {}, {}, {}};
      Series rs{fmt::format("W_{}", kAxis[i]), colour, Series::Style::points, {}, {}, {}};
      std::vector<std::pair<double, double>> line_points;
      for (const auto& s : r.steps) {
        if (s.role != "fit" || !single_axis(s.applied_nT, j)) continue;
        const double x = s.applied_nT[j], y = s.mean_nT[i] - reference(s)[i];
        const double line = (*p.b_ij_nT)(i, j) + p.A(i, j) * x;
        pts.x.push_back(x);
        pts.y.push_back(y);
        line_points.emplace_back(x, line);
        rs.x.push_back(x);
        rs.y.push_back(y - line);
        rs.err.push_back(2.0 * s.sem_nT[i]);
      }
      std::sort(line_points.begin(), line_points.end());
      for (const auto& [x, y] : line_points) {
        fit.x.push_back(x);
        fit.y.push_back(y);
      }
      lines.series.push_back(pts);
      lines.series.push_back(fit);
      res.series.push_back(rs);
    }
    lines.lines.push_back({0.0, "", kGrey, true});
    res.lines.push_back({0.0, "", kGrey, true});
    const std::string from =
        referenced ? "the zero-field mean of its power session (the fit's reference)" : "B0";
    out.push_back({fmt::format("output-{}", kAxis[j]), "output",
                   fmt::format("Output of every axis minus {} against the field applied on {} "
                               "alone, with the fitted lines b_i{} + a_i{}·B_{} (paper Fig. 3).",
                               from, kAxis[j], kAxis[j], kAxis[j], kAxis[j]),
                   lines});
    residuals.push_back({fmt::format("residuals-{}", kAxis[j]), "residuals",
                         fmt::format("Residuals of the lines, input on {}, each dwell against the "
                                     "reference the fit used, with ±2 standard errors of each "
                                     "step mean.",
                                     kAxis[j]),
                         res});
  }
  out.insert(out.end(), residuals.begin(), residuals.end());
}

void validation(const Report& r, std::vector<Figure>& out) {
  if (!r.validation || r.validation->vectors.empty()) return;
  const auto& v = *r.validation;
  Plot plot;
  plot.title = "validation: error of the corrected field";
  plot.x = {"validation vector", true};
  plot.y = {"corrected − applied (nT)", false};
  bool with_u = false;
  for (int i = 0; i < 3; ++i) {
    Series s{fmt::format("axis {}", kAxis[i]),
             kAxisColours[static_cast<std::size_t>(i)],
             Series::Style::points,
             {},
             {},
             {}};
    for (std::size_t k = 0; k < v.vectors.size(); ++k) {
      // The three axes side by side at each vector.
      s.x.push_back(static_cast<double>(k + 1) + 0.18 * (i - 1));
      s.y.push_back(v.vectors[k].error_nT[i]);
      if (v.vectors[k].U_nT) {
        s.err.push_back((*v.vectors[k].U_nT)[i]);
        with_u = true;
      }
    }
    plot.series.push_back(s);
  }
  plot.lines.push_back({v.figures.limit_per_axis_nT,
                        fmt::format("limit ±{:g} nT", v.figures.limit_per_axis_nT), kLimit, true});
  plot.lines.push_back({-v.figures.limit_per_axis_nT, "", kLimit, true});
  plot.lines.push_back({0.0, "", kGrey, false});
  out.push_back({"validation", "validation",
                 std::string("Error of each axis of the corrected field at every validation "
                             "vector") +
                     (with_u ? ", with its expanded uncertainty U," : "") +
                     " against the per-axis limit.",
                 plot});
}

void history(const Report& r, std::vector<Figure>& out) {
  if (r.history.size() < 2) return;
  for (int i = 0; i < 3; ++i) {
    Plot b0, a;
    b0.title = fmt::format("history of B0 {}", kAxis[i]);
    a.title = fmt::format("history of A {}{}", kAxis[i], kAxis[i]);
    b0.x = a.x = {"run", true};
    b0.y = {fmt::format("B0_{} (nT)", kAxis[i]), false};
    a.y = {fmt::format("A_{}{}", kAxis[i], kAxis[i]), false};
    const auto colour = kAxisColours[static_cast<std::size_t>(i)];
    Series sb{"±U", colour, Series::Style::band, {}, {}, {}};
    Series sa{"±U", colour, Series::Style::band, {}, {}, {}};
    for (const auto& h : r.history) {
      sb.x.push_back(static_cast<double>(h.run));
      sb.y.push_back(h.B0_nT[i]);
      sb.err.push_back(h.U.B0_nT[i]);
      sa.x.push_back(static_cast<double>(h.run));
      sa.y.push_back(h.A(i, i));
      sa.err.push_back(h.U.A(i, i));
    }
    b0.series = {sb};
    a.series = {sa};
    out.push_back({fmt::format("history-B0-{}", kAxis[i]), "history-B0",
                   fmt::format("B0 {} of the serial's calibrations, with each one's U.", kAxis[i]),
                   b0});
    out.push_back(
        {fmt::format("history-A-{}{}", kAxis[i], kAxis[i]), "history-A",
         fmt::format("A {}{} of the serial's calibrations, with each one's U.", kAxis[i], kAxis[i]),
         a});
  }
}

}  // namespace

std::vector<Figure> report_figures(const Report& r) {
  std::vector<Figure> out;
  zero_field(r, out);
  output_and_residuals(r, out);
  validation(r, out);
  history(r, out);
  // The history's B0 panels first, then A's.
  std::stable_sort(out.begin(), out.end(), [](const Figure& a, const Figure& b) {
    auto rank = [](const std::string& g) { return g == "history-A" ? 1 : 0; };
    return rank(a.group) < rank(b.group);
  });
  return out;
}

}  // namespace hb::report::figures
