#include "hb/calib/step_stats.hpp"

#include <algorithm>
#include <cmath>
#include <string>

namespace hb::calib {

namespace {

constexpr double kPi = 3.14159265358979323846;

}  // namespace

double rounding_sigma_nT(double quantum_nT, double noise_sigma_nT) {
  if (!(quantum_nT > 0.0)) return 0.0;
  const double r = noise_sigma_nT / quantum_nT;
  double sum = 0.0;
  for (int k = 1; k <= 1000; ++k) {
    const double kk = static_cast<double>(k) * static_cast<double>(k);
    const double term = std::exp(-4.0 * kPi * kPi * kk * r * r) / kk;
    sum += term;
    if (term < 1e-16 * sum) break;
  }
  // Without noise the sum is π²/6 and ρ = q/√12; the series converges slowly there, so its
  // tail beyond k = 1000 (about 1/1000) is added back in closed form.
  if (r == 0.0) sum = kPi * kPi / 6.0;
  return quantum_nT * std::sqrt(sum / (2.0 * kPi * kPi));
}

double rounded_spread_variance_nT2(double quantum_nT, double noise_sigma_nT) {
  const double rho = rounding_sigma_nT(quantum_nT, noise_sigma_nT);
  return std::max(0.0,
                  noise_sigma_nT * noise_sigma_nT + quantum_nT * quantum_nT / 12.0 - rho * rho);
}

void account_for_rounding(const std::vector<StepStats*>& dwells, double quantum_nT) {
  if (!(quantum_nT > 0.0)) return;
  Vec3 ss = Vec3::Zero();
  double dof = 0.0;
  for (const StepStats* s : dwells) {
    if (s->n < 2) continue;
    const double f = static_cast<double>(s->n - 1);
    ss += f * s->sd_nT.cwiseAbs2();
    dof += f;
  }
  if (dof == 0.0) return;
  Vec3 rounding;
  for (int i = 0; i < 3; ++i) {
    const double v = ss(i) / dof;
    // The spread grows with σ from 0, so bisection finds the σ that gives the pooled one.
    double lo = 0.0, hi = std::sqrt(v) + quantum_nT;
    for (int it = 0; it < 100; ++it) {
      const double mid = (lo + hi) / 2.0;
      (rounded_spread_variance_nT2(quantum_nT, mid) < v ? lo : hi) = mid;
    }
    rounding(i) = rounding_sigma_nT(quantum_nT, (lo + hi) / 2.0);
  }
  for (StepStats* s : dwells) {
    if (s->n < 2) continue;
    s->rounding_nT = rounding;
    s->sem_nT =
        (s->sd_nT.cwiseAbs2() / static_cast<double>(s->n) + rounding.cwiseAbs2()).cwiseSqrt();
  }
}

StepStats step_stats(const std::vector<Vec3>& valid_samples_nT, std::size_t n_invalid) {
  const std::size_t n = valid_samples_nT.size();
  if (n == 0) {
    throw CalibError("step statistics: no valid sample (" + std::to_string(n_invalid) +
                     " invalid)");
  }
  StepStats s;
  s.n = n;
  s.n_invalid = n_invalid;
  s.min_nT = valid_samples_nT.front();
  s.max_nT = valid_samples_nT.front();
  Vec3 sum = Vec3::Zero();
  for (std::size_t k = 0; k < n; ++k) {
    const Vec3& v = valid_samples_nT[k];
    if (!v.allFinite()) {
      throw CalibError("step statistics: sample " + std::to_string(k) + " is not finite");
    }
    sum += v;
    s.min_nT = s.min_nT.cwiseMin(v);
    s.max_nT = s.max_nT.cwiseMax(v);
  }
  s.mean_nT = sum / static_cast<double>(n);
  // Two passes: the spread is a few nT on a mean of up to ~10⁵ nT, so summing squares of
  // raw values would cancel catastrophically.
  if (n > 1) {
    Vec3 ss = Vec3::Zero();
    for (const Vec3& v : valid_samples_nT) ss += (v - s.mean_nT).cwiseAbs2();
    s.sd_nT = (ss / static_cast<double>(n - 1)).cwiseSqrt();
    s.sem_nT = s.sd_nT / std::sqrt(static_cast<double>(n));
  }
  return s;
}

}  // namespace hb::calib
