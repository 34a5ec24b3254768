#pragma once
// Tallies for Monte-Carlo checks of reported uncertainties, with the tolerances that the
// number of trials allows.
#include <cmath>
#include <cstddef>

namespace hb::calib::testing {

// Four standard deviations: the checks below are a few dozen at once, and at 4σ the
// chance that any one fails on a correct implementation is ~1e-4 each.
inline constexpr double kSigmas = 4.0;
// P(|z| > 3) for a Gaussian.
inline constexpr double kOutside3Sigma = 0.0027;

struct Tally {
  std::size_t n = 0;
  double sum = 0.0, sum_sq = 0.0, sum_reported_var = 0.0;
  std::size_t outside_3sigma = 0;
  void add(double error, double reported_sigma) {
    ++n;
    sum += error;
    sum_sq += error * error;
    sum_reported_var += reported_sigma * reported_sigma;
    if (std::abs(error) > 3.0 * reported_sigma) ++outside_3sigma;
  }
  double mean() const { return sum / static_cast<double>(n); }
  double sd() const {
    return std::sqrt((sum_sq - sum * sum / static_cast<double>(n)) / static_cast<double>(n - 1));
  }
  // √(mean reported σ²): unbiased for the variance even when σ is itself estimated.
  double rms_reported() const { return std::sqrt(sum_reported_var / static_cast<double>(n)); }
};

// Relative tolerance on sd/σ from M trials: a sample sd has relative sd 1/√(2(M−1)).
// `reported_rel_var` is the relative variance of one reported σ² (0 when σ is exact); its
// mean over M trials adds reported_rel_var/(4M) to the variance of the log ratio.
inline double ratio_tolerance(std::size_t trials, double reported_rel_var = 0.0) {
  const double m = static_cast<double>(trials);
  return kSigmas * std::sqrt(1.0 / (2.0 * (m - 1.0)) + reported_rel_var / (4.0 * m));
}

// Most misses of a 3σ interval that T Gaussian trials allow: binomial mean + 3 sd.
inline double max_outside_3sigma(std::size_t trials) {
  const double t = static_cast<double>(trials);
  return t * kOutside3Sigma + 3.0 * std::sqrt(t * kOutside3Sigma * (1.0 - kOutside3Sigma));
}

}  // namespace hb::calib::testing
