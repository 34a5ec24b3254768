#pragma once
// The sensor's noise as its zero-field sessions show it: the white-noise level, the Allan
// deviation over averaging time and the drift within a session. Pure: readings in, figures
// out.
#include <vector>

#include "hb/calib/types.hpp"

namespace hb::calib {

// One zero-field session: its valid readings and their times on the run's clock.
struct NoiseSeries {
  std::vector<double> t_s;
  std::vector<Vec3> field_nT;
};

struct AllanPoint {
  double tau_s = 0.0;
  Vec3 adev_nT = Vec3::Zero();
  std::size_t pairs = 0;  // differences of consecutive averages it pools over the sessions
};

struct NoiseCharacter {
  double sample_interval_s = 0.0;  // the median interval between readings
  // One-sided white-noise density: the reading's white σ (from first differences, which a
  // slow drift does not reach) times √(2·Δt).
  Vec3 white_nT_per_rtHz = Vec3::Zero();
  // Non-overlapping Allan deviation at τ = Δt, 2Δt, 4Δt, … pooled over the sessions, up to
  // the τ that still leaves 8 differences. White noise falls as 1/√τ; a flattening or rise
  // is flicker or drift.
  std::vector<AllanPoint> allan;
  // The RMS over the sessions of each session's least-squares slope, per minute.
  Vec3 drift_nT_per_min = Vec3::Zero();
  std::size_t sessions = 0;
};

// Sessions with fewer than 3 readings are left out; with none left, an empty character
// (sessions == 0).
NoiseCharacter characterise_noise(const std::vector<NoiseSeries>& sessions);

}  // namespace hb::calib
