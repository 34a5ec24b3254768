#include "hb/analysis/interval.hpp"

#include <algorithm>
#include <cmath>

#include <boost/math/distributions/students_t.hpp>

namespace hb::analysis {

IntervalProposal propose_interval(const std::map<std::string, std::vector<DriftPoint>>& points) {
  IntervalProposal p;
  for (const auto& [name, pts] : points) {
    ParameterDrift d;
    d.name = name;
    d.n = pts.size();
    if (pts.empty()) continue;
    double t0 = pts.front().t_days, t1 = t0, mt = 0, my = 0, mu = 0;
    for (const auto& x : pts) {
      t0 = std::min(t0, x.t_days);
      t1 = std::max(t1, x.t_days);
      mt += x.t_days;
      my += x.value;
      mu += x.U;
    }
    const double n = static_cast<double>(pts.size());
    mt /= n;
    my /= n;
    d.U = mu / n;
    p.span_days = std::max(p.span_days, t1 - t0);
    double sxx = 0, sxy = 0;
    for (const auto& x : pts) {
      sxx += (x.t_days - mt) * (x.t_days - mt);
      sxy += (x.t_days - mt) * (x.value - my);
    }
    if (pts.size() >= kIntervalMinCalibrations && sxx > 0) {
      d.slope_per_day = sxy / sxx;
      double rss = 0;
      for (const auto& x : pts) {
        const double e = x.value - (my + d.slope_per_day * (x.t_days - mt));
        rss += e * e;
      }
      d.slope_se = std::sqrt(rss / (n - 2.0) / sxx);
      // Two-sided 95 % on n − 2 degrees of freedom: a few calibrations prove little.
      const boost::math::students_t t(n - 2.0);
      const double t95 = boost::math::quantile(boost::math::complement(t, 0.025));
      d.significant = std::abs(d.slope_per_day) > t95 * d.slope_se && d.slope_per_day != 0.0;
      if (d.significant && d.U > 0) d.days_to_U = d.U / std::abs(d.slope_per_day);
    }
    if (d.days_to_U && (!p.days || *d.days_to_U < *p.days)) {
      p.days = d.days_to_U;
      p.limiting = name;
    }
    p.parameters.push_back(d);
  }
  return p;
}

}  // namespace hb::analysis
