// What goes into a fit: the steps checked, the zero-field sessions, the field-on points
// referenced to them and their weights, and the design check.
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <map>
#include <optional>
#include <utility>

#include "fit_parts.hpp"
#include "hb/calib/design.hpp"

namespace hb::calib::fit_detail {

namespace {

// A standard error this small against its mean is rounding in the mean's arithmetic over
// readings that were all the same (1293.333… repeated), not a measured noise: it counts as 0.
bool sem_known(const Point& p, int axis) {
  return p.sem_nT(axis) > 1e-9 * std::max(1.0, std::abs(p.o->stats.mean_nT(axis)));
}

}  // namespace

std::string where(const Observation& o) {
  char text[96];
  std::snprintf(text, sizeof text, "step at (%g, %g, %g) nT", o.applied_nT.x(), o.applied_nT.y(),
                o.applied_nT.z());
  return text;
}

void require_usable(const Observation& o) {
  const StepStats& s = o.stats;
  if (s.n == 0) throw CalibError(where(o) + ": no valid sample");
  if (!o.applied_nT.allFinite() || !s.mean_nT.allFinite() || !s.sem_nT.allFinite() ||
      (s.sem_nT.array() < 0.0).any()) {
    throw CalibError(where(o) + ": non-finite field, mean or standard error");
  }
}

std::string where_step(const Observation& o) {
  return o.step >= 0 ? "step " + std::to_string(o.step) + " " + where(o) : where(o);
}

ZeroField zero_field(const std::vector<Observation>& observations, bool by_power_session) {
  std::vector<SessionMean> sessions;
  std::map<std::pair<int, int>, std::size_t> index_of;
  ZeroField z;
  for (const Observation& o : observations) {
    if (o.role != Role::zero_field) continue;
    require_usable(o);
    if (!o.applied_nT.isZero(0.0)) throw CalibError("zero-field " + where(o) + " is not at 0");
    if (o.power_session >= 0) z.by_power_session[o.power_session].add(o);
    std::optional<std::pair<int, int>> key;
    if (by_power_session && o.power_session >= 0)
      key = {0, o.power_session};
    else if (o.session >= 0)
      key = {1, o.session};
    std::size_t k = sessions.size();
    if (key) {
      const auto [it, inserted] = index_of.try_emplace(*key, k);
      k = it->second;
      if (inserted) sessions.emplace_back();
    } else {
      sessions.emplace_back();
    }
    sessions[k].add(o);
    ++z.n_steps;
  }
  z.K = sessions.size();
  if (sessions.empty()) return z;
  for (const SessionMean& s : sessions) z.session_means_nT.push_back(s.mean());
  const double ns = static_cast<double>(sessions.size());
  for (const Vec3& m : z.session_means_nT) z.B0_nT += m;
  z.B0_nT /= ns;
  if (sessions.size() > 1) {
    Vec3 ss = Vec3::Zero();
    for (const Vec3& m : z.session_means_nT) ss += (m - z.B0_nT).cwiseAbs2();
    z.spread_sd_nT = (ss / (ns - 1.0)).cwiseSqrt();
    // The spread contains the power-up offsets as well as the noise of each mean. Of a few
    // sessions it can come out below that noise (two equal means of quantised readings give
    // 0), and B0 is never known better than its means' noise: σ(B0) is at least √Σ sem²/K.
    Vec3 noise_var = Vec3::Zero();
    for (const SessionMean& s : sessions) noise_var += s.sem().cwiseAbs2();
    z.B0_sigma_nT = (z.spread_sd_nT.cwiseAbs2() / ns).cwiseMax(noise_var / (ns * ns)).cwiseSqrt();
  } else {
    z.B0_sigma_nT = sessions[0].sem();
    z.single_n = sessions[0].n;
  }
  return z;
}

CovarianceComponent component(std::string source, char type, double dof) {
  CovarianceComponent c;
  c.source = std::move(source);
  c.type = type;
  c.dof = dof;
  return c;
}

// Points are weighted by 1/sem² only when every point has a standard error on every axis
// from at least kMinSamplesForWeights samples; otherwise the noise is taken as unknown
// (design.hpp says why the limit).
bool all_sems_usable(const std::vector<Point>& points) {
  for (const Point& p : points) {
    if (p.o->stats.n < kMinSamplesForWeights) return false;
    for (int i = 0; i < 3; ++i)
      if (!sem_known(p, i)) return false;
  }
  return true;
}

// A dwell whose readings on an axis were all one count has a standard error of 0 there: a
// quiet, quantised sensor, not a perfect one. Weighted by 1/0 it would take its line over, and
// taken as "no noise known" it would switch every line to unweighted; it is weighted instead
// with the median of the other points' standard errors on that axis (same sensor, same
// noise), and said so. Only where such points are the exception: when most of an axis's
// standard errors are 0, the sensor is quieter than a count and its noise is not known from
// the dwells (the lines then go unweighted, and two-level lines are not determined).
void settle_zero_sems(std::vector<Point>& points, std::vector<Diagnostic>& diagnostics) {
  for (int i = 0; i < 3; ++i) {
    std::vector<double> positive;
    for (const Point& p : points)
      if (p.o->stats.n >= kMinSamplesForWeights && p.sem_nT(i) > 0.0)
        positive.push_back(p.sem_nT(i));
    if (positive.empty()) continue;
    std::sort(positive.begin(), positive.end());
    const std::size_t m = positive.size() / 2;
    const double median =
        positive.size() % 2 == 1 ? positive[m] : 0.5 * (positive[m - 1] + positive[m]);
    for (Point& p : points) {
      if (p.o->stats.n < kMinSamplesForWeights || sem_known(p, i)) continue;
      p.sem_nT(i) = median;
      char text[200];
      std::snprintf(text, sizeof text,
                    "step %d: every reading on axis %s was the same count (standard error 0); "
                    "weighted with the other points' median standard error, %.3g nT",
                    p.o->step, axis_name(i), median);
      diagnostics.push_back({"zero_sem", text, p.o->step});
    }
  }
}

std::vector<Point> reference_points(const std::vector<const Observation*>& obs, const ZeroField& z,
                                    const FitOptions& options, const Vec3& fallback_nT) {
  std::vector<Point> points;
  for (const Observation* o : obs) {
    Point p{o, false, fallback_nT, o->stats.sem_nT};
    if (options.estimator == Estimator::session_referenced && o->power_session >= 0) {
      const auto it = z.by_power_session.find(o->power_session);
      if (it != z.by_power_session.end()) {
        p.session_referenced = true;
        p.reference_nT = it->second.mean();
      }
    }
    points.push_back(p);
  }
  return points;
}

std::vector<double> sample_dofs(const std::vector<Point>& points) {
  std::vector<double> d;
  for (const Point& p : points) d.push_back(std::max(1.0, static_cast<double>(p.o->stats.n) - 1.0));
  return d;
}

void require_design(Model model, const std::vector<Observation>& observations) {
  std::vector<DesignPoint> points;
  for (const Observation& o : observations) {
    DesignPoint p;
    p.role = o.role;
    p.applied_nT = o.applied_nT;
    points.push_back(p);
  }
  if (const auto why = design_shortfall(model, points))
    throw CalibError(std::string(to_string(model)) + ": " + *why);
}

}  // namespace hb::calib::fit_detail
