#pragma once
// Synthetic runs for the fit tests: step means generated from a known truth, with or
// without Gaussian noise, shaped like the paper recipe (zero-field sessions, then
// single-axis sweeps in one power session).
#include <cmath>
#include <random>
#include <vector>

#include "hb/calib/fit.hpp"

namespace hb::calib::testing {

// Not the paper's numbers, and b_ij differs per excitation axis j, so a fit that mixes
// up axes or uses the paper's values cannot pass.
struct Truth {
  Vec3 B0_nT{150.0, -820.0, 410.0};
  Mat3 b_ij_nT = (Mat3() << -4.0, 2.5, -7.0,  //
                  9.0, -3.0, 1.5,             //
                  0.5, 6.0, -12.0)
                     .finished();
  Mat3 A = (Mat3() << 1.021, 0.013, -0.030,  //
            -0.008, 0.987, 0.021,            //
            0.017, -0.044, 1.006)
               .finished();
  Vec3 W(const Vec3& B_nT) const {
    Vec3 w = B0_nT + A * B_nT;
    for (int j = 0; j < 3; ++j) {
      if (B_nT(j) != 0.0) w += b_ij_nT.col(j);
    }
    return w;
  }
};

struct RunShape {
  std::vector<double> levels_nT;  // per axis
  double sample_sigma_nT = 5.0;
  std::size_t samples_per_step = 100;
  std::size_t sessions = 10;
  std::size_t samples_per_session = 1200;
  double session_sigma_nT = 3.0;  // σ of the offset drawn at each power-up
  // The sweeps run in a power session of their own (the recipe) or in the last zero-field
  // session (no new offset).
  bool sweeps_in_own_session = true;
};

inline std::vector<double> paper_levels() {
  std::vector<double> v;
  for (int k = 1; k <= 10; ++k) v.push_back(500.0 * k);
  return v;
}

inline StepStats stats_of(const Vec3& mean_nT, double sample_sigma_nT, std::size_t n) {
  StepStats s;
  s.n = n;
  s.mean_nT = mean_nT;
  s.sd_nT = Vec3::Constant(sample_sigma_nT);
  s.sem_nT = Vec3::Constant(sample_sigma_nT / std::sqrt(static_cast<double>(n)));
  s.min_nT = mean_nT;
  s.max_nT = mean_nT;
  return s;
}

// rng == nullptr: noise-free means with sem 0 (the unweighted path).
inline std::vector<Observation> make_run(const Truth& truth, const RunShape& shape,
                                         std::mt19937_64* rng) {
  std::normal_distribution<double> gauss(0.0, 1.0);
  auto draw = [&](double sigma) {
    return rng ? Vec3(Vec3::NullaryExpr([&] { return sigma * gauss(*rng); })) : Vec3::Zero();
  };
  const double noise = rng ? shape.sample_sigma_nT : 0.0;
  std::vector<Observation> obs;
  Vec3 offset = Vec3::Zero();
  const double session_mean_sigma =
      shape.sample_sigma_nT / std::sqrt(static_cast<double>(shape.samples_per_session));
  for (std::size_t k = 0; k < shape.sessions; ++k) {
    offset = draw(shape.session_sigma_nT);
    Observation o;
    o.role = Role::zero_field;
    o.session = static_cast<int>(k);
    o.stats =
        stats_of(truth.B0_nT + offset + draw(session_mean_sigma), noise, shape.samples_per_session);
    obs.push_back(o);
  }
  if (shape.sweeps_in_own_session) offset = draw(shape.session_sigma_nT);
  const double step_mean_sigma =
      shape.sample_sigma_nT / std::sqrt(static_cast<double>(shape.samples_per_step));
  for (int j = 0; j < 3; ++j) {
    for (double level : shape.levels_nT) {
      Observation o;
      o.role = Role::fit;
      o.applied_nT = Vec3::Zero();
      o.applied_nT(j) = level;
      o.stats = stats_of(truth.W(o.applied_nT) + offset + draw(step_mean_sigma), noise,
                         shape.samples_per_step);
      obs.push_back(o);
    }
  }
  return obs;
}

}  // namespace hb::calib::testing
