#include "hb/report/control_charts.hpp"

#include <cairo-pdf.h>
#include <cairo-svg.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <stdexcept>

#include <fmt/format.h>
#include <fmt/ranges.h>

#include "figures/plot.hpp"
#include "hb/analysis/document.hpp"
#include "hb/analysis/document_json.hpp"
#include "hb/calib/uncertainty.hpp"
#include "hb/common/errors.hpp"

namespace hb::report {

namespace {

struct Reading {
  std::string name, label;
};

const std::vector<Reading>& readings() {
  static const std::vector<Reading> r = {{"B0_x_nT", "B0 x (nT)"},
                                         {"B0_y_nT", "B0 y (nT)"},
                                         {"B0_z_nT", "B0 z (nT)"},
                                         {"scale_x", "scale x"},
                                         {"scale_y", "scale y"},
                                         {"scale_z", "scale z"},
                                         {"nonorth_yz_deg", "non-orthogonality yz (°)"},
                                         {"nonorth_zx_deg", "non-orthogonality zx (°)"},
                                         {"nonorth_xy_deg", "non-orthogonality xy (°)"},
                                         {"validation_rms_nT", "validation rms error (nT)"}};
  return r;
}

// One run's values by parameter, with their U where the fit gives one.
std::map<std::string, std::pair<double, std::optional<double>>> values_of(
    const analysis::FitSummary& f, const std::optional<db::ValidationRecord>& v,
    const std::string& where) {
  std::map<std::string, std::pair<double, std::optional<double>>> out;
  const auto U = analysis::expanded_or_2sigma(f);
  const char* axes[] = {"x", "y", "z"};
  const char* pairs[] = {"yz", "zx", "xy"};
  analysis::Decomposition d;
  if (f.decomposition) {
    d = *f.decomposition;
  } else {
    const auto c = calib::decompose(f.A);
    d = {c.scale, c.non_orthogonality_deg, c.misalignment_deg};
  }
  for (int i = 0; i < 3; ++i) {
    out[fmt::format("B0_{}_nT", axes[i])] = {f.B0_nT[i], std::optional<double>(U.B0_nT[i])};
    std::optional<double> u_scale, u_angle;
    if (U.decomposition) {
      u_scale = U.decomposition->scale[i];
      u_angle = U.decomposition->non_orthogonality_deg[i];
    }
    out[fmt::format("scale_{}", axes[i])] = {d.scale[i], u_scale};
    out[fmt::format("nonorth_{}_deg", pairs[i])] = {d.non_orthogonality_deg[i], u_angle};
  }
  if (v) {
    const auto rows =
        analysis::stored::validation_rows_from_json(nlohmann::json::parse(v->vectors_json), where);
    if (!rows.empty()) {
      double sum = 0.0;
      for (const auto& r : rows) sum += r.error_nT.squaredNorm();
      out["validation_rms_nT"] = {std::sqrt(sum / static_cast<double>(rows.size())), std::nullopt};
    }
  }
  return out;
}

std::vector<const ParameterChart*> chosen(const ControlCharts& c, const std::string& only) {
  std::vector<const ParameterChart*> out;
  for (const auto& p : c.parameters)
    if (only.empty() || p.name == only) out.push_back(&p);
  if (out.empty())
    throw common::InputError("no parameter '" + only + "' to chart (" +
                             fmt::format("{}", fmt::join(chart_parameters(), ", ")) + ")");
  return out;
}

// The individuals chart and the moving-range chart of one parameter.
std::pair<figures::Plot, figures::Plot> plots_of(const ParameterChart& p,
                                                 const std::string& serial) {
  figures::Plot ind;
  ind.title = fmt::format("{}: {} (individuals)", serial, p.label);
  ind.x = {"run (oldest first)", true};
  ind.y = {p.label, false};
  figures::Series line{"value", figures::kAxisColours[2], figures::Series::Style::line, {}, {}, {}};
  figures::Series flagged{
      "rule broken", figures::kLimit, figures::Series::Style::points, {}, {}, {}};
  figures::Series ewma{"EWMA", {0.55, 0.40, 0.70}, figures::Series::Style::line, {}, {}, {}};
  for (std::size_t i = 0; i < p.points.size(); ++i) {
    const double n = static_cast<double>(i + 1);
    line.x.push_back(n);
    line.y.push_back(p.points[i].value);
    if (!p.chart.rules_at(i).empty()) {
      flagged.x.push_back(n);
      flagged.y.push_back(p.points[i].value);
    }
    if (i < p.chart.ewma.size()) {
      ewma.x.push_back(n);
      ewma.y.push_back(p.chart.ewma[i]);
    }
  }
  figures::Series dots{"", figures::kAxisColours[2], figures::Series::Style::points, line.x, line.y,
                       {}};
  ind.series = {line, dots};
  if (!ewma.x.empty()) ind.series.push_back(ewma);
  if (!flagged.x.empty()) ind.series.push_back(flagged);
  figures::Plot mr;
  mr.title = fmt::format("{}: {} (moving range)", serial, p.label);
  mr.x = {"run (oldest first)", true};
  mr.y = {"moving range", false};
  figures::Series range{"moving range", figures::kGrey, figures::Series::Style::line, {}, {}, {}};
  for (std::size_t i = 0; i < p.chart.moving_range.size(); ++i) {
    range.x.push_back(static_cast<double>(i + 2));
    range.y.push_back(p.chart.moving_range[i]);
  }
  mr.series = {range};
  if (p.chart.limits) {
    const auto& l = *p.chart.limits;
    const std::string from = p.chart.frozen ? "frozen" : "first 20 runs";
    ind.lines = {{l.center, "center (" + from + ")", figures::kGrey, false},
                 {p.chart.ucl(), "UCL +3σ", figures::kLimit, true},
                 {p.chart.lcl(), "LCL −3σ", figures::kLimit, true},
                 {l.center + 2.0 * l.sigma, "±2σ", {0.85, 0.6, 0.3}, true},
                 {l.center - 2.0 * l.sigma, "", {0.85, 0.6, 0.3}, true}};
    mr.lines = {{p.chart.mr_center, "mean MR", figures::kGrey, false},
                {p.chart.mr_ucl, "UCL", figures::kLimit, true}};
  }
  return {ind, mr};
}

cairo_status_t append(void* closure, const unsigned char* data, unsigned int length) {
  static_cast<std::string*>(closure)->append(reinterpret_cast<const char*>(data), length);
  return CAIRO_STATUS_SUCCESS;
}

std::string finish(cairo_surface_t* surface, cairo_t* cr, std::string& out) {
  cairo_destroy(cr);
  cairo_surface_finish(surface);
  const cairo_status_t status = cairo_surface_status(surface);
  cairo_surface_destroy(surface);
  if (status != CAIRO_STATUS_SUCCESS)
    throw std::runtime_error(std::string("control chart: ") + cairo_status_to_string(status));
  return out;
}

}  // namespace

const std::vector<std::string>& chart_parameters() {
  static const std::vector<std::string> names = [] {
    std::vector<std::string> n;
    for (const auto& r : readings()) n.push_back(r.name);
    return n;
  }();
  return names;
}

ControlCharts build_control_charts(db::RunReader& store, const std::string& serial,
                                   const FrozenLimits& frozen) {
  ControlCharts c;
  c.serial = serial;
  auto runs = store.runs(serial);  // newest first
  std::map<std::string, ParameterChart> by_name;
  for (const auto& r : readings()) by_name[r.name] = ParameterChart{r.name, r.label, {}, {}};
  for (auto it = runs.rbegin(); it != runs.rend(); ++it) {
    if (it->status != common::RunStatus::completed) continue;
    const auto fits = store.fits(it->id);
    if (fits.empty()) continue;
    const std::string model = fits.front().model;
    const auto fit = store.latest_fit(it->id, model);
    const std::string where = fmt::format("run {}'s fit", it->id);
    const auto summary =
        analysis::FitSummary::from_json(nlohmann::json::parse(fit->parameters_json), where);
    const auto values = values_of(summary, store.latest_validation(it->id, model), where);
    for (const auto& [name, value] : values)
      by_name[name].points.push_back({it->id, it->started_at, value.first, value.second});
    c.latest_run = it->id;
    c.latest_started = it->started_at;
  }
  if (!c.latest_run)
    throw common::NotFoundError("serial " + serial + ": no completed run with a fit to chart");
  for (const auto& r : readings()) {
    ParameterChart p = by_name[r.name];
    std::vector<double> v;
    for (const auto& pt : p.points) v.push_back(pt.value);
    const auto f = frozen.find(r.name);
    p.chart = analysis::control_chart(
        v, f == frozen.end() ? std::nullopt : std::optional<analysis::ChartLimits>(f->second));
    // A validation error that shrinks is no fault of the bench: only its rise is watched.
    if (r.name == "validation_rms_nT" && p.chart.limits) {
      const double center = p.chart.limits->center;
      std::erase_if(p.chart.violations, [&](const analysis::ChartViolation& x) {
        return p.chart.values[x.index] < center ||
               (x.rule == "ewma" && p.chart.ewma[x.index] < center);
      });
    }
    if (!p.points.empty() && p.points.back().run == *c.latest_run &&
        !p.chart.rules_at(p.points.size() - 1).empty())
      c.in_control = false;
    c.parameters.push_back(std::move(p));
  }
  return c;
}

namespace {

// Days since 1970 of an ISO 8601 UTC time, with its fraction.
std::optional<double> days_of(const std::string& iso) {
  int y = 0;
  unsigned mo = 0, d = 0, h = 0, mi = 0;
  double s = 0;
  if (std::sscanf(iso.c_str(), "%4d-%2u-%2uT%2u:%2u:%lf", &y, &mo, &d, &h, &mi, &s) < 3)
    return std::nullopt;
  const std::chrono::year_month_day ymd{std::chrono::year{y}, std::chrono::month{mo},
                                        std::chrono::day{d}};
  if (!ymd.ok()) return std::nullopt;
  return static_cast<double>(std::chrono::sys_days{ymd}.time_since_epoch().count()) +
         (h * 3600.0 + mi * 60.0 + s) / 86400.0;
}

}  // namespace

analysis::IntervalProposal history_interval(db::RunReader& store, const std::string& serial,
                                            std::optional<int64_t> up_to_run) {
  std::map<std::string, std::vector<analysis::DriftPoint>> points;
  auto runs = store.runs(serial);  // newest first
  bool reached = !up_to_run;
  for (const auto& run : runs) {
    if (!reached && run.id == *up_to_run) reached = true;
    if (!reached || run.status != common::RunStatus::completed || run.purpose != "calibration")
      continue;
    const auto fits = store.fits(run.id);
    const auto t = days_of(run.started_at);
    if (fits.empty() || !t) continue;
    const auto fit = store.latest_fit(run.id, fits.front().model);
    const std::string where = fmt::format("run {}'s fit", run.id);
    const auto summary =
        analysis::FitSummary::from_json(nlohmann::json::parse(fit->parameters_json), where);
    for (const auto& [name, value] : values_of(summary, std::nullopt, where))
      if (value.second && *value.second > 0)
        points[name].push_back({*t, value.first, *value.second});
  }
  return analysis::propose_interval(points);
}

std::string interval_text(const analysis::IntervalProposal& p, const std::string& serial) {
  std::string out;
  std::size_t n = 0;
  for (const auto& d : p.parameters) n = std::max(n, d.n);
  out += fmt::format("serial {}: {} calibrations over {:.0f} days\n", serial, n, p.span_days);
  for (const auto& d : p.parameters) {
    if (d.n < analysis::kIntervalMinCalibrations) continue;
    out += fmt::format("  {:<16} drift {:+.4g} per day (± {:.2g}), U {:.4g}: ", d.name,
                       d.slope_per_day, d.slope_se, d.U);
    out += d.days_to_U ? fmt::format("reaches U in {:.0f} days\n", std::floor(*d.days_to_U))
                       : std::string("no significant drift\n");
  }
  if (n < analysis::kIntervalMinCalibrations)
    out += fmt::format("proposed interval: none (fewer than {} calibrations)\n",
                       analysis::kIntervalMinCalibrations);
  else if (p.days)
    out += fmt::format(
        "proposed interval: {:.0f} days, set by {}: the time its drift takes to use up the "
        "uncertainty it is certified with\n",
        std::floor(*p.days), p.limiting);
  else
    out += fmt::format(
        "proposed interval: none from drift (no parameter drifts significantly); the history "
        "supports at least its span, {:.0f} days\n",
        p.span_days);
  return out;
}

nlohmann::json interval_json(const analysis::IntervalProposal& p, const std::string& serial) {
  using nlohmann::json;
  json params = json::object();
  for (const auto& d : p.parameters)
    params[d.name] = {{"calibrations", d.n},
                      {"drift_per_day", d.slope_per_day},
                      {"drift_se_per_day", d.slope_se},
                      {"U", d.U},
                      {"significant", d.significant},
                      {"days_to_U", d.days_to_U ? json(*d.days_to_U) : json(nullptr)}};
  return {{"serial", serial},
          {"span_days", p.span_days},
          {"interval_days", p.days ? json(std::floor(*p.days)) : json(nullptr)},
          {"limiting", p.days ? json(p.limiting) : json(nullptr)},
          {"parameters", params}};
}

bool BenchComparison::any_flagged() const {
  return std::any_of(numbers.begin(), numbers.end(), [](const EnNumber& e) { return e.flagged(); });
}

BenchComparison compare_benches(db::RunReader& store, const std::string& serial) {
  BenchComparison c;
  c.serial = serial;
  std::vector<std::map<std::string, std::pair<double, std::optional<double>>>> values;
  for (const auto& run : store.runs(serial)) {  // newest first: the first of each bench
    if (run.status != common::RunStatus::completed) continue;
    const bool seen = std::any_of(c.benches.begin(), c.benches.end(),
                                  [&](const BenchResult& b) { return b.station == run.station; });
    const auto fits = store.fits(run.id);
    if (seen || fits.empty()) continue;
    const auto fit = store.latest_fit(run.id, fits.front().model);
    const std::string where = fmt::format("run {}'s fit", run.id);
    values.push_back(values_of(
        analysis::FitSummary::from_json(nlohmann::json::parse(fit->parameters_json), where),
        std::nullopt, where));
    c.benches.push_back({run.station, run.id, run.started_at});
  }
  for (std::size_t i = 0; i < c.benches.size(); ++i)
    for (std::size_t j = i + 1; j < c.benches.size(); ++j)
      for (const auto& name : chart_parameters()) {
        const auto a = values[i].find(name), b = values[j].find(name);
        if (a == values[i].end() || b == values[j].end() || !a->second.second || !b->second.second)
          continue;
        EnNumber e{name, i, j, b->second.first - a->second.first, 0.0, 0.0};
        e.U = std::hypot(*a->second.second, *b->second.second);
        if (e.U <= 0) continue;
        e.En = std::abs(e.difference) / e.U;
        c.numbers.push_back(e);
      }
  return c;
}

std::string comparison_text(const BenchComparison& c) {
  std::string out = fmt::format("serial {}: latest completed run on {} bench{}\n", c.serial,
                                c.benches.size(), c.benches.size() == 1 ? "" : "es");
  for (const auto& b : c.benches)
    out += fmt::format("  {}: run {} of {}\n", b.station, b.run, b.started);
  if (c.benches.size() < 2) return out + "nothing to compare: one bench only\n";
  out += fmt::format("{:<18} {:<24} {:>12} {:>12} {:>7}\n", "parameter", "benches", "difference",
                     "U", "En");
  for (const auto& e : c.numbers)
    out += fmt::format("{:<18} {:<24} {:>12.4g} {:>12.4g} {:>7.2f}{}\n", e.parameter,
                       c.benches[e.first].station + " / " + c.benches[e.second].station,
                       e.difference, e.U, e.En, e.flagged() ? "  |En| > 1" : "");
  const auto flagged = std::count_if(c.numbers.begin(), c.numbers.end(),
                                     [](const EnNumber& e) { return e.flagged(); });
  return out + (flagged ? fmt::format("{} of {} comparisons disagree (|En| > 1)\n", flagged,
                                      c.numbers.size())
                        : fmt::format("the benches agree: every |En| <= 1 ({} comparisons)\n",
                                      c.numbers.size()));
}

nlohmann::json comparison_json(const BenchComparison& c) {
  using nlohmann::json;
  json benches = json::array(), numbers = json::array();
  for (const auto& b : c.benches)
    benches.push_back({{"station", b.station}, {"run", b.run}, {"started", b.started}});
  for (const auto& e : c.numbers)
    numbers.push_back({{"parameter", e.parameter},
                       {"first", c.benches[e.first].station},
                       {"second", c.benches[e.second].station},
                       {"difference", e.difference},
                       {"U", e.U},
                       {"En", e.En},
                       {"flagged", e.flagged()}});
  return {{"serial", c.serial}, {"benches", benches}, {"en", numbers}, {"agree", !c.any_flagged()}};
}

nlohmann::json control_charts_json(const ControlCharts& c, const std::string& only) {
  using nlohmann::json;
  json params = json::object();
  for (const ParameterChart* p : chosen(c, only)) {
    json points = json::array();
    for (const auto& pt : p->points)
      points.push_back({{"run", pt.run},
                        {"started", pt.started},
                        {"value", pt.value},
                        {"U", pt.U ? json(*pt.U) : json(nullptr)}});
    json violations = json::array();
    for (const auto& v : p->chart.violations)
      violations.push_back({{"run", p->points[v.index].run}, {"rule", v.rule}});
    const bool set = p->chart.limits.has_value();
    params[p->name] = {{"label", p->label},
                       {"center", set ? json(p->chart.limits->center) : json(nullptr)},
                       {"sigma", set ? json(p->chart.limits->sigma) : json(nullptr)},
                       {"ucl", set ? json(p->chart.ucl()) : json(nullptr)},
                       {"lcl", set ? json(p->chart.lcl()) : json(nullptr)},
                       {"frozen", p->chart.frozen},
                       {"baseline_runs", p->chart.baseline_points},
                       {"points", points},
                       {"violations", violations}};
  }
  return {{"serial", c.serial},
          {"in_control", c.in_control},
          {"latest_run", c.latest_run ? json(*c.latest_run) : json(nullptr)},
          {"parameters", params}};
}

std::string render_control_charts_svg(const ControlCharts& c, const std::string& only) {
  const auto params = chosen(c, only);
  constexpr double kW = 640, kIndH = 260, kMrH = 170;
  const double h = static_cast<double>(params.size()) * (kIndH + kMrH);
  std::string out;
  cairo_surface_t* surface = cairo_svg_surface_create_for_stream(append, &out, kW, h);
  cairo_svg_surface_restrict_to_version(surface, CAIRO_SVG_VERSION_1_1);
  cairo_t* cr = cairo_create(surface);
  cairo_set_source_rgb(cr, 1, 1, 1);
  cairo_paint(cr);
  double y = 0;
  for (const ParameterChart* p : params) {
    const auto [ind, mr] = plots_of(*p, c.serial);
    figures::draw(cr, ind, 0, y, kW, kIndH);
    figures::draw(cr, mr, 0, y + kIndH, kW, kMrH);
    y += kIndH + kMrH;
  }
  return finish(surface, cr, out);
}

std::string render_control_charts_pdf(const ControlCharts& c, const std::string& only) {
  const auto params = chosen(c, only);
  constexpr double kPageW = 595.28, kPageH = 841.89, kMargin = 40;
  constexpr double kW = kPageW - 2 * kMargin, kIndH = 220, kMrH = 130;
  std::string out;
  cairo_surface_t* surface = cairo_pdf_surface_create_for_stream(append, &out, kPageW, kPageH);
  cairo_pdf_surface_set_metadata(surface, CAIRO_PDF_METADATA_TITLE,
                                 ("Control charts of check standard " + c.serial).c_str());
  cairo_t* cr = cairo_create(surface);
  for (std::size_t i = 0; i < params.size(); i += 2) {
    figures::draw_text(cr,
                       fmt::format("Control charts · check standard {} · {} · page {} of {}",
                                   c.serial, c.in_control ? "in control" : "OUT OF CONTROL",
                                   i / 2 + 1, (params.size() + 1) / 2),
                       "DejaVu Sans 9", kMargin, 18, kW, {0.3, 0.3, 0.3}, false);
    for (std::size_t k = i; k < std::min(params.size(), i + 2); ++k) {
      const double y = kMargin + static_cast<double>(k - i) * (kIndH + kMrH + 20);
      const auto [ind, mr] = plots_of(*params[k], c.serial);
      figures::draw(cr, ind, kMargin, y, kW, kIndH);
      figures::draw(cr, mr, kMargin, y + kIndH, kW, kMrH);
    }
    cairo_show_page(cr);
  }
  return finish(surface, cr, out);
}

}  // namespace hb::report
