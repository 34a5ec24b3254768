#pragma once
// Per-step statistics, the input of every fit (docs/calibration.md "Step statistics").
#include <cstddef>
#include <vector>

#include "hb/calib/types.hpp"

namespace hb::calib {

struct StepStats {
  std::size_t n = 0;          // valid samples used
  std::size_t n_invalid = 0;  // samples excluded by the caller (flagged invalid), counted only
  Vec3 mean_nT = Vec3::Zero();
  Vec3 sd_nT = Vec3::Zero();   // sample standard deviation (n − 1); 0 when n == 1
  Vec3 sem_nT = Vec3::Zero();  // sd/√n; 0 when n == 1, which the fits read as "unknown"
  Vec3 min_nT = Vec3::Zero();
  Vec3 max_nT = Vec3::Zero();
};

// Statistics of a step's valid samples. Throws CalibError when there is no sample or a
// sample is not finite.
StepStats step_stats(const std::vector<Vec3>& valid_samples_nT, std::size_t n_invalid = 0);

}  // namespace hb::calib
