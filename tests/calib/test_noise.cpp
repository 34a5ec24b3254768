// The zero-field noise figures against what white noise and a ramp must give: the white level
// σ·√(2Δt), an Allan deviation that falls as 1/√τ, and the slope of a drift. Tolerances are
// the estimators' own spread over the readings used.
#include <gtest/gtest.h>

#include <cmath>
#include <random>

#include "hb/calib/noise.hpp"

namespace hb::calib {
namespace {

// `sessions` of `n` readings at 10 Hz: white noise of σ per axis, plus `ramp` nT/s on x.
std::vector<NoiseSeries> sessions_of(std::size_t sessions, std::size_t n, double sigma, double ramp,
                                     unsigned seed) {
  std::mt19937_64 rng(seed);
  std::normal_distribution<double> g(0.0, sigma);
  std::vector<NoiseSeries> out;
  for (std::size_t s = 0; s < sessions; ++s) {
    NoiseSeries x;
    for (std::size_t k = 0; k < n; ++k) {
      const double t = 100.0 * static_cast<double>(s) + 0.1 * static_cast<double>(k);
      x.t_s.push_back(t);
      x.field_nT.push_back(
          Vec3(g(rng) + ramp * (t - 100.0 * static_cast<double>(s)), g(rng), g(rng)));
    }
    out.push_back(x);
  }
  return out;
}

TEST(Noise, WhiteNoiseGivesItsLevelAndAnAllanDeviationFallingAsOneOverRootTau) {
  // 10 sessions of 1200 readings (the paper's), σ = 5 nT.
  const auto c = characterise_noise(sessions_of(10, 1200, 5.0, 0.0, 1));
  EXPECT_EQ(c.sessions, 10u);
  EXPECT_NEAR(c.sample_interval_s, 0.1, 1e-9);
  // σ from 11 990 first differences: relative sd about 1/√(2·11990) ≈ 0.65 %; 4 of them.
  const double expected = 5.0 * std::sqrt(2.0 * 0.1);
  for (int i = 0; i < 3; ++i) EXPECT_NEAR(c.white_nT_per_rtHz(i), expected, 0.026 * expected);
  ASSERT_GE(c.allan.size(), 8u);
  for (const auto& a : c.allan) {
    // σ_A(τ) = σ/√m for white noise; relative sd 1/√(2·pairs), 4 of them.
    const double m = a.tau_s / 0.1;
    const double want = 5.0 / std::sqrt(m);
    const double tol = 4.0 / std::sqrt(2.0 * static_cast<double>(a.pairs));
    for (int i = 0; i < 3; ++i) EXPECT_NEAR(a.adev_nT(i), want, tol * want) << "tau " << a.tau_s;
    EXPECT_GE(a.pairs, 8u);
  }
  // No drift: each session's slope is noise alone, σ/√Stt = 5/√(1.44·10⁶ s²) = 0.25 nT/min;
  // their RMS over 10 sessions stays well within 0.5.
  EXPECT_LT(c.drift_nT_per_min.maxCoeff(), 0.5);
}

TEST(Noise, ARampIsTheDriftAndDoesNotReachTheWhiteLevel) {
  // 0.05 nT/s on x: 3 nT/min, over 120 s sessions that is 6 nT, more than the noise.
  const auto c = characterise_noise(sessions_of(10, 1200, 5.0, 0.05, 2));
  EXPECT_NEAR(c.drift_nT_per_min(0), 3.0, 0.3);
  EXPECT_LT(c.drift_nT_per_min(1), 0.5);
  // First differences remove a ramp: the white level is that of the noise alone.
  EXPECT_NEAR(c.white_nT_per_rtHz(0), c.white_nT_per_rtHz(1), 0.04 * c.white_nT_per_rtHz(1));
}

TEST(Noise, TooFewReadingsGiveNoFigures) {
  EXPECT_EQ(characterise_noise({}).sessions, 0u);
  EXPECT_EQ(characterise_noise(sessions_of(3, 2, 5.0, 0.0, 3)).sessions, 0u);
  EXPECT_TRUE(characterise_noise(sessions_of(1, 10, 5.0, 0.0, 3)).allan.size() < 2);
}

}  // namespace
}  // namespace hb::calib
