#include <gtest/gtest.h>

#include <cmath>

#include "hb/sim/sensor_model.hpp"

namespace hb::sim {
namespace {

constexpr double kQ = SensorModel::kNanoteslaPerCount;

// A world whose coils are settled at `field_nT` by t = 20 s (the step's residue is
// e^{-20/0.3} of it, far below 1e-20 nT).
struct World {
  explicit World(SimConfig c = {}) : config(c), world(config, *clock) {}
  void settle_at(const Vec3& field_nT) {
    world.coil.set_setpoint_nT(field_nT);
    world.coil.write_control(CoilSystem::kControlOutputEnable);
    clock->sleep_until(clock->now_s() + 20.0);
  }
  SimConfig config;
  std::unique_ptr<instruments::Clock> clock = instruments::make_virtual_clock();
  SimWorld world;
};

// A sensor whose truth makes every term visible and exact: no noise, no quantisation.
SimConfig exact_config() {
  SimConfig c;
  c.coil.noise_nT = 0.0;
  c.sensor.noise_nT = 0.0;
  c.sensor.session_sigma_nT = 0.0;
  c.sensor.quantize = false;
  c.sensor.B0_nT = {0.0, 0.0, 0.0};
  c.sensor.A = {{{1, 0, 0}, {0, 1, 0}, {0, 0, 1}}};
  for (std::size_t i = 0; i < 3; ++i) {
    for (std::size_t j = 0; j < 3; ++j) c.sensor.b_ij_nT[i][j] = 10.0 * (i + 1) + (j + 1);
  }
  return c;
}

TEST(SensorModel, MeanReadingMatchesTheTruthWithinNoise) {
  World w;  // the paper's HMR2300R
  const Vec3 B{1000.0, 2000.0, 3000.0};
  w.settle_at(B);
  const SensorTruth& truth = w.world.sensor.truth();
  const Vec3 delta = w.world.sensor.session_offset_nT();
  constexpr int kN = 4000;
  Vec3 sum{}, sum2{};
  for (int k = 0; k < kN; ++k) {
    const auto r = w.world.sensor.sample(20.0 + 0.01 * k);
    for (std::size_t i = 0; i < 3; ++i) {
      sum[i] += r.field_nT[i];
      sum2[i] += r.field_nT[i] * r.field_nT[i];
    }
  }
  for (std::size_t i = 0; i < 3; ++i) {
    double expected = truth.B0_nT[i] + delta[i];
    double a2 = 0.0;
    for (std::size_t j = 0; j < 3; ++j) {
      expected += truth.b_ij_nT[i][j] + truth.A[i][j] * B[j];
      a2 += truth.A[i][j] * truth.A[i][j];
    }
    // σ² = sensor noise² + q²/12 (quantisation, uniform because the 5 nT noise dithers the
    // 6.67 nT step) + coil residual noise² through row i of A.
    const double cn = w.config.coil.noise_nT;
    const double sigma = std::sqrt(truth.noise_nT * truth.noise_nT + kQ * kQ / 12.0 + cn * cn * a2);
    const double mean = sum[i] / kN, sd = std::sqrt(sum2[i] / kN - mean * mean);
    EXPECT_NEAR(mean, expected, 5.0 * sigma / std::sqrt(kN)) << "axis " << i;
    EXPECT_NEAR(sd, sigma, 5.0 * sigma / std::sqrt(2.0 * kN)) << "axis " << i;
  }
}

TEST(SensorModel, QuantisedToCounts) {
  World w;
  w.settle_at({1234.0, -4321.0, 777.0});
  for (int k = 0; k < 50; ++k) {
    const auto r = w.world.sensor.sample(20.0 + 0.1 * k);
    for (std::size_t i = 0; i < 3; ++i) {
      EXPECT_DOUBLE_EQ(r.field_nT[i], r.counts[i] * kQ);
      const double n = r.field_nT[i] / kQ;
      EXPECT_NEAR(n, std::round(n), 1e-9);
    }
  }
}

TEST(SensorModel, UnquantisedKeepsTheRawValueAndRoundsCounts) {
  SimConfig c = exact_config();
  c.sensor.B0_nT = {0.3, 0.0, 0.0};  // 0.3 nT is 0.045 counts: visible only unquantised
  World w(c);
  const auto r = w.world.sensor.sample(0.0);
  EXPECT_NEAR(r.field_nT[0], 0.3, 1e-12);
  EXPECT_EQ(r.counts[0], 0);
}

TEST(SensorModel, ClampsToTheTwoGaussRange) {
  SimConfig c = exact_config();
  c.sensor.B0_nT = {250000.0, -250000.0, 0.0};
  World w(c);
  const auto r = w.world.sensor.sample(0.0);
  EXPECT_EQ(r.counts[0], SensorModel::kMaxCounts);
  EXPECT_EQ(r.counts[1], -SensorModel::kMaxCounts);
  EXPECT_DOUBLE_EQ(r.field_nT[0], 200000.0);
}

TEST(SensorModel, AdditionalShiftOnlyFromAxesCarryingAField) {
  World w(exact_config());
  // x carries 5 nT, below the 10 nT threshold: only y contributes b_·y.
  w.settle_at({5.0, 5000.0, 0.0});
  const auto r = w.world.sensor.sample(w.clock->now_s());
  EXPECT_NEAR(r.field_nT[0], 5.0 + 12.0, 1e-6);
  EXPECT_NEAR(r.field_nT[1], 5000.0 + 22.0, 1e-6);
  EXPECT_NEAR(r.field_nT[2], 0.0 + 32.0, 1e-6);
  // Zero field: no b at all, W = B0 (= 0 here).
  w.settle_at({0.0, 0.0, 0.0});
  const auto z = w.world.sensor.sample(w.clock->now_s());
  for (double x : z.field_nT) EXPECT_NEAR(x, 0.0, 1e-6);
}

TEST(SensorModel, PowerUpRestoresFactorySettingsAndInvalidatesThreeReadings) {
  World w;
  auto& s = w.world.sensor;
  for (int k = 0; k < 3; ++k) EXPECT_FALSE(s.sample(0.1 * k).valid) << k;  // powered at start
  EXPECT_TRUE(s.sample(0.3).valid);
  SensorSettings fast;
  fast.rate_sps = 100;
  fast.binary = true;
  s.apply(fast);
  const Vec3 before = s.session_offset_nT();
  w.world.coil.set_dut_power(false);
  EXPECT_FALSE(s.powered());
  EXPECT_THROW(s.sample(1.0), std::logic_error);
  w.world.coil.set_dut_power(true);
  EXPECT_EQ(s.settings().rate_sps, 20);
  EXPECT_FALSE(s.settings().binary);
  EXPECT_NE(s.session_offset_nT(), before);
  EXPECT_EQ(s.power_ups(), 2u);
  for (int k = 0; k < 3; ++k) EXPECT_FALSE(s.sample(1.0 + 0.1 * k).valid) << k;
  EXPECT_TRUE(s.sample(1.3).valid);
  s.set_reset_pulse();
  for (int k = 0; k < 3; ++k) EXPECT_FALSE(s.sample(2.0 + 0.1 * k).valid) << k;
  EXPECT_TRUE(s.sample(2.3).valid);
  EXPECT_EQ(s.settings().rate_sps, 20);
}

TEST(SensorModel, SessionOffsetSpreadIsSessionSigma) {
  World w;
  constexpr int kN = 600;
  Vec3 sum{}, sum2{};
  for (int k = 0; k < kN; ++k) {
    w.world.coil.set_dut_power(false);
    w.world.coil.set_dut_power(true);
    const Vec3 d = w.world.sensor.session_offset_nT();
    for (std::size_t i = 0; i < 3; ++i) {
      sum[i] += d[i];
      sum2[i] += d[i] * d[i];
    }
  }
  const double sigma = w.config.sensor.session_sigma_nT;
  for (std::size_t i = 0; i < 3; ++i) {
    const double mean = sum[i] / kN, sd = std::sqrt(sum2[i] / kN - mean * mean);
    // Mean within 5σ/√N; sample sd within 5σ/√(2N).
    EXPECT_NEAR(mean, 0.0, 5.0 * sigma / std::sqrt(kN)) << "axis " << i;
    EXPECT_NEAR(sd, sigma, 5.0 * sigma / std::sqrt(2.0 * kN)) << "axis " << i;
  }
}

TEST(SensorModel, ApplyRefusesWhatTheSensorDoesNotOffer) {
  World w;
  SensorSettings s;
  s.rate_sps = 15;
  EXPECT_THROW(w.world.sensor.apply(s), std::invalid_argument);
  s.rate_sps = 154;
  s.baud = 4800;
  EXPECT_THROW(w.world.sensor.apply(s), std::invalid_argument);
  EXPECT_EQ(w.world.sensor.settings().rate_sps, 20);
}

std::vector<SensorReading> run(std::uint64_t seed) {
  SimConfig c;
  c.seed = seed;
  World w(c);
  w.settle_at({1000.0, 0.0, -500.0});
  std::vector<SensorReading> out;
  for (int k = 0; k < 20; ++k) out.push_back(w.world.sensor.sample(20.0 + 0.1 * k));
  w.world.coil.set_dut_power(false);
  w.world.coil.set_dut_power(true);
  for (int k = 0; k < 20; ++k) out.push_back(w.world.sensor.sample(22.0 + 0.1 * k));
  return out;
}

TEST(SensorModel, SameSeedSameReadingsOtherSeedOthers) {
  const auto a = run(42), b = run(42), c = run(43);
  ASSERT_EQ(a.size(), b.size());
  std::size_t differ = 0;
  for (std::size_t k = 0; k < a.size(); ++k) {
    EXPECT_EQ(a[k].counts, b[k].counts) << k;
    EXPECT_EQ(a[k].valid, b[k].valid) << k;
    differ += a[k].counts != c[k].counts;
  }
  // With 5 nT noise on a 6.67 nT step, a count repeats by chance with p ≈ 0.4 per axis,
  // so all 3 axes of one reading match with p ≈ 0.06: most of 40 readings must differ.
  EXPECT_GT(differ, a.size() / 2);
}

}  // namespace
}  // namespace hb::sim
