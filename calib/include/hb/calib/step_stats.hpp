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
  Vec3 sd_nT = Vec3::Zero();  // sample standard deviation (n − 1); 0 when n == 1
  // The standard uncertainty of the mean: sd/√n combined with what rounding to counts leaves
  // in it (rounding_nT); 0 when n == 1, which the fits read as "unknown".
  Vec3 sem_nT = Vec3::Zero();
  // The part of the mean's uncertainty that rounding leaves however many readings are
  // averaged (rounding_sigma_nT of the noise the spread shows); 0 without a quantum.
  Vec3 rounding_nT = Vec3::Zero();
  Vec3 min_nT = Vec3::Zero();
  Vec3 max_nT = Vec3::Zero();
};

// What rounding readings to counts of `quantum_nT` leaves in the mean of a dwell at a steady
// field under Gaussian noise of σ (noise_sigma_nT), however many readings it averages: the
// mean's bias is a periodic function of the field, Σₖ (−1)ᵏ q/(πk)·e^(−2π²k²σ²/q²)·sin(2πkx/q)
// (the Fourier series of rounding, smoothed by the noise), whose RMS over fields is
// ρ(σ) = √(Σₖ q²/(2π²k²)·e^(−4π²k²σ²/q²)): q/√12 without noise, negligible from σ ≈ q/2 on.
double rounding_sigma_nT(double quantum_nT, double noise_sigma_nT);

// The spread a dwell's readings show on average under that noise: σ² + q²/12 − ρ(σ)² (the
// rounding's variance less the part that stays in the mean); 0 without noise.
double rounded_spread_variance_nT2(double quantum_nT, double noise_sigma_nT);

// Statistics of a step's valid samples. Throws CalibError when there is no sample or a
// sample is not finite.
StepStats step_stats(const std::vector<Vec3>& valid_samples_nT, std::size_t n_invalid = 0);

// Adds to each dwell's sem what rounding to counts of `quantum_nT` leaves in its mean. The
// noise under the rounding is one property of the sensor, so it is taken from the dwells'
// pooled spread (solving rounded_spread_variance_nT2 for σ, per axis), not from each dwell,
// whose few toggles between two counts say little about it. A quantum of 0 changes nothing.
void account_for_rounding(const std::vector<StepStats*>& dwells, double quantum_nT);

}  // namespace hb::calib
