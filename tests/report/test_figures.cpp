// Figures a reader trusts: round tick values (1-2-5), labelled axes with units, legends,
// error bars and ±U bands, residuals per axis, history one panel per axis.
#include <cmath>

#include "figures/plot.hpp"
#include "figures/report_figures.hpp"
#include "hb/report/report.hpp"
#include "run_fixture.hpp"

namespace hb::test {
namespace {

using figures::nice_ticks;

// Every tick a whole multiple of one step that is 1, 2 or 5 times a power of ten.
void expect_nice(const std::vector<double>& ticks, double lo, double hi) {
  ASSERT_GE(ticks.size(), 2u);
  const double step = ticks[1] - ticks[0];
  const double mantissa = step / std::pow(10.0, std::floor(std::log10(step)));
  EXPECT_TRUE(std::fabs(mantissa - 1) < 1e-6 || std::fabs(mantissa - 2) < 1e-6 ||
              std::fabs(mantissa - 5) < 1e-6 || std::fabs(mantissa - 10) < 1e-6)
      << step;
  for (double t : ticks) {
    EXPECT_NEAR(t / step, std::round(t / step), 1e-6) << t;
    EXPECT_GE(t, lo - 1e-9);
    EXPECT_LE(t, hi + 1e-9);
  }
}

TEST(Figures, TicksAreRoundNumbers) {
  // The range that used to give -393.8, 1001, 2396.
  const auto t = nice_ticks(-393.8, 5200.0);
  expect_nice(t, -393.8, 5200.0);
  EXPECT_EQ(t.front(), 0.0);
  EXPECT_EQ(t[1], 1000.0);
  expect_nice(nice_ticks(0.94712, 0.94781), 0.94712, 0.94781);
  expect_nice(nice_ticks(-50.0, 50.0), -50.0, 50.0);
  const auto counts = nice_ticks(0.5, 10.5, 6, true);
  for (double c : counts) EXPECT_EQ(c, std::round(c));
  EXPECT_EQ(figures::tick_label(0.9475, 0.0005), "0.9475");
  EXPECT_EQ(figures::tick_label(2000, 1000), "2000");
}

class ReportFigures : public RunFixtureTest {
 protected:
  Report report_with_history() {
    auto store = open_store(db_path());
    const std::string cal = quick_calibration();
    run(store, cal, 1);
    const auto last = run(store, cal, 2);
    return build_report(store, last.run_id, "");
  }
};

TEST_F(ReportFigures, EveryFigureHasUnitsALegendAndItsUncertainty) {
  const Report r = report_with_history();
  const auto figs = figures::report_figures(r);
  std::map<std::string, int> groups;
  for (const auto& f : figs) {
    ++groups[f.group];
    EXPECT_FALSE(f.plot.title.empty()) << f.id;
    EXPECT_FALSE(f.caption.empty()) << f.id;
    EXPECT_FALSE(f.plot.x.label.empty()) << f.id;
    EXPECT_FALSE(f.plot.y.label.empty()) << f.id;
    bool legend = false;
    for (const auto& s : f.plot.series) legend = legend || !s.label.empty();
    EXPECT_TRUE(legend) << f.id;
  }
  // One panel per axis: zero field, Fig. 3, residuals, history of B0 and of A's diagonal.
  for (const char* g : {"zero-field", "output", "residuals", "history-B0", "history-A"})
    EXPECT_EQ(groups[g], 3) << g;
  EXPECT_EQ(groups["validation"], 1);
  for (const auto& f : figs) {
    if (f.group == "residuals")
      for (const auto& s : f.plot.series) {
        ASSERT_EQ(s.err.size(), s.x.size()) << "±2 standard errors on every residual";
        for (double e : s.err) EXPECT_GT(e, 0.0);
      }
    if (f.group.rfind("history", 0) == 0) {
      ASSERT_EQ(f.plot.series.size(), 1u);
      EXPECT_EQ(f.plot.series[0].style, figures::Series::Style::band);
      EXPECT_EQ(f.plot.series[0].x.size(), 2u);
    }
    if (f.group == "validation") {
      EXPECT_EQ(f.plot.lines.front().y, 50.0) << "the limit is drawn";
    }
  }
}

// The residuals of the lines sat near +4 nT on W_x and W_y on every input axis: they were taken
// from the mean B0, not from the zero-field mean of the sweep's own power session that the
// session-referenced fit measures each dwell from.
TEST_F(ReportFigures, TheResidualsOfTheLinesAreCentredOnZeroWhateverThePowerUpOffsets) {
  // A sensor whose offset moves by 30 nT (1σ) at each power-up: residuals from B0 would carry
  // the sweep session's offset, of that order, on every point.
  auto store = open_store(db_path());
  NewRun run;
  run.db_path = db_path();
  run.config.sim = {{"sensor", {{"session_sigma_nT", 30.0}}}};
  RunHooks hooks;
  hooks.assume_yes = true;
  const auto end = run_recipe(store, load_recipe(recipe("hmr2300-paper.json")), run, hooks);
  const Report r = build_report(store, end.run_id, "");
  ASSERT_EQ(r.parameters.estimator, calib::Estimator::session_referenced);
  ASSERT_GT(r.parameters.session_spread_sd_nT.minCoeff(), 5.0) << "the offsets did spread";
  int panels = 0;
  for (const auto& f : figures::report_figures(r)) {
    if (f.group != "residuals") continue;
    ++panels;
    for (const auto& s : f.plot.series) {
      ASSERT_FALSE(s.y.empty()) << f.id;
      // Each residual has the noise of its dwell mean, sem = err / 2; the mean of n of them
      // has at most √Σsem² / n (the line's own fit only pulls them towards zero). Four of
      // those: a correct residual is outside once in about 16 000 panels.
      double mean = 0.0, var = 0.0;
      for (std::size_t k = 0; k < s.y.size(); ++k) {
        mean += s.y[k];
        var += (s.err[k] / 2) * (s.err[k] / 2);
      }
      const double n = static_cast<double>(s.y.size());
      mean /= n;
      EXPECT_LT(std::fabs(mean), 4.0 * std::sqrt(var) / n) << f.id << " " << s.label;
    }
  }
  EXPECT_EQ(panels, 3);
}

TEST_F(ReportFigures, OneDrawingCodeGivesSvgAndPng) {
  const Report r = report_with_history();
  const auto figs = figures::report_figures(r);
  ASSERT_FALSE(figs.empty());
  const std::string svg = figures::to_svg(figs.front().plot, 170, 113);
  EXPECT_NE(svg.find("<svg"), std::string::npos);
  const std::string png = figures::to_png(figs.front().plot, 170, 113);
  EXPECT_EQ(png.substr(1, 3), "PNG");
  const std::string pdf = render_pdf(r);
  EXPECT_EQ(pdf.rfind("%PDF-", 0), 0u);
}

}  // namespace
}  // namespace hb::test
