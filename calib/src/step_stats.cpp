#include "hb/calib/step_stats.hpp"

#include <cmath>
#include <string>

namespace hb::calib {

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
