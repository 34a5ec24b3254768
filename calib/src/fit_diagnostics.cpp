// What a fit says about its data beside the numbers: pooled noise, repeats that disagree, the
// zero-field sessions it had.
#include <algorithm>
#include <cstdio>
#include <map>
#include <tuple>
#include <vector>

#include "fit_parts.hpp"

namespace hb::calib::fit_detail {

void pool_noise(FitResult& r, const std::vector<Observation>& observations) {
  Vec3 ss = Vec3::Zero();
  double dof = 0.0;
  for (const Observation& o : observations) {
    if (o.role != Role::zero_field && o.role != Role::fit) continue;
    if (o.stats.n < 2) continue;
    const double d = static_cast<double>(o.stats.n - 1);
    ss += d * o.stats.sd_nT.cwiseAbs2();
    dof += d;
  }
  r.sample_sd_dof = dof;
  if (dof > 0.0) r.sample_sd_nT = (ss / dof).cwiseSqrt();
}

void check_repeats(const std::vector<Observation>& observations, FitResult& r) {
  std::vector<const Observation*> fit;
  for (const Observation& o : observations)
    if (o.role == Role::fit && !o.applied_nT.isZero(0.0)) fit.push_back(&o);
  // Only dwells at the same field in the same power session are compared: grouped first, so a
  // plan of many distinct fields costs its length, not its square.
  std::map<std::tuple<double, double, double, int>, std::vector<std::size_t>> repeats;
  for (std::size_t a = 0; a < fit.size(); ++a) {
    const Vec3& f = fit[a]->applied_nT;
    repeats[{f.x(), f.y(), f.z(), fit[a]->power_session}].push_back(a);
  }
  for (std::size_t a = 0; a < fit.size(); ++a) {
    const Vec3& f = fit[a]->applied_nT;
    const auto& same = repeats[{f.x(), f.y(), f.z(), fit[a]->power_session}];
    for (auto it = std::upper_bound(same.begin(), same.end(), a); it != same.end(); ++it) {
      const Observation& x = *fit[a];
      const Observation& y = *fit[*it];
      const Vec3 sd = (x.stats.sem_nT.cwiseAbs2() + y.stats.sem_nT.cwiseAbs2()).cwiseSqrt();
      if ((sd.array() <= 0.0).any()) continue;
      const Vec3 d = y.stats.mean_nT - x.stats.mean_nT;
      const double z = (d.array() / sd.array()).abs().maxCoeff();
      if (z <= 4.0) continue;
      char text[200];
      std::snprintf(text, sizeof text,
                    "the dwells at (%g, %g, %g) nT differ by (%.1f, %.1f, %.1f) nT, %.1f times "
                    "their noise: hysteresis or drift",
                    x.applied_nT.x(), x.applied_nT.y(), x.applied_nT.z(), d.x(), d.y(), d.z(), z);
      r.diagnostics.push_back({"hysteresis", text, y.step});
    }
  }
}

void common_diagnostics(const ZeroField& z, const std::vector<Point>& points,
                        const FitOptions& options, FitResult& r) {
  if (z.K == 0 && !options.station.sensor_repeatability_nT) {
    r.diagnostics.push_back(
        {"no_zero_field",
         "no zero-field session: the power-up repeatability is not measured, so the expanded "
         "uncertainties of the offset and of every corrected reading are not determined",
         -1});
  }
  if (z.K == 1) {
    r.diagnostics.push_back(
        {"single_session",
         options.station.sensor_repeatability_nT
             ? "one zero-field session: the power-up repeatability is the station's figure, not "
               "measured"
             : "one zero-field session: the power-up repeatability is not measured, so B0's "
               "expanded uncertainty and that of every corrected reading are not determined "
               "(give the station's sensor_repeatability_nT, or record more sessions)",
         -1});
  }
  if (options.estimator == Estimator::session_referenced) {
    for (const Point& p : points) {
      if (p.session_referenced) continue;
      r.diagnostics.push_back(
          {"sweep_without_session_zero",
           "the field-on dwells from " + where_step(*p.o) +
               " ran in a power session without a zero-field dwell: they are referenced to B0 "
               "and carry that session's offset",
           p.o->step});
      break;
    }
  }
}

}  // namespace hb::calib::fit_detail
