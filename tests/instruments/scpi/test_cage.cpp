// The supply cage's controller on the supply interface: the calibration's algebra, the limits,
// the slew and the safe state, with simulated supplies on a virtual clock.
#include "hb/cage/supply_cage.hpp"

#include <gtest/gtest.h>

#include <cmath>

#include "../test_support.hpp"
#include "hb/sim/supply_cage.hpp"

namespace hb::cage {
namespace {

// A K with cross-coupling and an ambient field; not the simulator's defaults, so the test
// does not depend on them.
const CageCalibration kCal{
    {{{50000.0, 800.0, -400.0}, {300.0, 52000.0, 600.0}, {-200.0, 700.0, 49000.0}}},
    {15000.0, -3000.0, 40000.0}};

// A supply that records every current written, on a SimSupply.
class RecordingSupply final : public instruments::CurrentSupply {
 public:
  RecordingSupply(sim::BipolarSupplyModel& m, instruments::Clock& clock)
      : inner_(m), clock_(clock) {}
  instruments::Identity identify() override { return inner_.identify(); }
  void set_current_A(double a) override {
    writes.push_back({clock_.now_s(), a});
    inner_.set_current_A(a);
  }
  double current_setpoint_A() override { return inner_.current_setpoint_A(); }
  double measure_current_A() override { return inner_.measure_current_A(); }
  void set_compliance_V(double v) override { inner_.set_compliance_V(v); }
  double measure_voltage_V() override { return inner_.measure_voltage_V(); }
  void set_output(bool on) override {
    if (!on) writes_at_off = writes.size();
    inner_.set_output(on);
  }
  bool output() override { return inner_.output(); }
  void reset() override { inner_.reset(); }
  std::vector<std::pair<double, double>> writes;  // (t_s, A)
  std::size_t writes_at_off = 0;

 private:
  sim::SimSupply inner_;
  instruments::Clock& clock_;
};

struct Bench {
  explicit Bench(double noise_A = 0.0) {
    config.cage.coil_matrix_nT_per_A = kCal.coil_matrix_nT_per_A;
    config.cage.ambient_nT = kCal.ambient_nT;
    config.cage.current_noise_A = noise_A;
    cage = std::make_unique<sim::SimCage>(config, *clock);
  }
  std::unique_ptr<SupplyCage> make(CageLimits limits = {}) {
    std::array<std::unique_ptr<instruments::CurrentSupply>, 3> s;
    for (std::size_t i = 0; i < 3; ++i) {
      auto r = std::make_unique<RecordingSupply>(cage->supply(i), *clock);
      recorders[i] = r.get();
      s[i] = std::move(r);
    }
    return std::make_unique<SupplyCage>(std::move(s), kCal, limits, *clock);
  }
  std::unique_ptr<instruments::Clock> clock = instruments::make_virtual_clock();
  sim::SimConfig config;
  std::unique_ptr<sim::SimCage> cage;
  std::array<RecordingSupply*, 3> recorders{};
};

TEST(SupplyCageMath, CurrentsAndFieldAreInverse) {
  const Mat3 inv = inverse(kCal.coil_matrix_nT_per_A);
  for (std::size_t i = 0; i < 3; ++i) {
    for (std::size_t j = 0; j < 3; ++j) {
      double sum = 0.0;
      for (std::size_t k = 0; k < 3; ++k) sum += kCal.coil_matrix_nT_per_A[i][k] * inv[k][j];
      EXPECT_NEAR(sum, i == j ? 1.0 : 0.0, 1e-12) << i << j;
    }
  }
  const Vec3 b{1234.0, -5678.0, 9012.0};
  const Vec3 back = field_for_currents(kCal, currents_for_field(kCal, b));
  for (std::size_t i = 0; i < 3; ++i) EXPECT_NEAR(back[i], b[i], 1e-9);
  // Zero field is not zero current: the ambient field is cancelled.
  const Vec3 zero = currents_for_field(kCal, {0.0, 0.0, 0.0});
  EXPECT_NEAR(zero[2], -40000.0 / 49000.0, 0.01);
  EXPECT_THROW(inverse({{{1.0, 2.0, 3.0}, {2.0, 4.0, 6.0}, {0.0, 0.0, 1.0}}}),
               std::invalid_argument);
}

TEST(SupplyCageMath, FieldLimitIsTheBoxWhoseCornersReachTheCurrentLimit) {
  const double limit_A = 2.0;
  const double l = field_limit_nT(kCal, limit_A);
  ASSERT_GT(l, 0.0);
  // Every corner of the box needs at most the limit, and one corner needs it exactly.
  double worst = 0.0;
  for (int corner = 0; corner < 8; ++corner) {
    const Vec3 b{corner & 1 ? l : -l, corner & 2 ? l : -l, corner & 4 ? l : -l};
    for (double a : currents_for_field(kCal, b)) worst = std::max(worst, std::abs(a));
  }
  EXPECT_NEAR(worst, limit_A, 1e-9);
}

TEST(SupplyCage, StartsFromTheSafeStateWhateverWasLeft) {
  Bench b;
  for (std::size_t i = 0; i < 3; ++i) {
    b.cage->supply(i).set_current_setpoint_A(-1.0 + 0.5 * static_cast<double>(i));
    b.cage->supply(i).set_output(true);
  }
  b.clock->sleep_for(1.0);
  CageLimits limits;
  limits.ramp_A_per_s = 2.0;
  auto cage = b.make(limits);
  for (std::size_t i = 0; i < 3; ++i) {
    EXPECT_FALSE(b.cage->supply(i).output());
    EXPECT_EQ(b.cage->supply(i).current_setpoint_A(), 0.0);
    // Ramped, not stepped: the output went off only after the current was brought to 0 A.
    const auto& w = b.recorders[i]->writes;
    ASSERT_FALSE(w.empty());
    ASSERT_GE(b.recorders[i]->writes_at_off, 1u);
    EXPECT_EQ(w[b.recorders[i]->writes_at_off - 1].second, 0.0);
  }
  EXPECT_GE(b.recorders[0]->writes.size(), 10u);  // 1 A at 2 A/s in 50 ms steps
}

TEST(SupplyCage, SetpointsAreSlewLimitedAndReachTheField) {
  Bench b;
  CageLimits limits;
  limits.ramp_A_per_s = 0.5;
  limits.step_s = 0.05;
  auto cage = b.make(limits);
  cage->set_output(true);
  const Vec3 target{20000.0, -10000.0, 5000.0};
  const double t0 = b.clock->now_s();
  cage->set_field(target);
  const Vec3 currents = currents_for_field(kCal, target);
  // Blocking: the slew (from 0 A, where the output was switched on) took at least the
  // largest change over the ramp rate.
  double largest = 0.0;
  for (double a : currents) largest = std::max(largest, std::abs(a));
  EXPECT_GE(b.clock->now_s() - t0, largest / 0.5 - limits.step_s - 1e-9);
  for (const auto* r : b.recorders) {
    for (std::size_t k = 1; k < r->writes.size(); ++k)
      EXPECT_LE(std::abs(r->writes[k].second - r->writes[k - 1].second), 0.5 * 0.05 + 1e-12);
  }
  b.clock->sleep_for(1.0);  // 20 τ of the default coil
  const Vec3 readback = cage->read_field();
  const Vec3 truth = b.cage->field_nT(b.clock->now_s());
  for (std::size_t i = 0; i < 3; ++i) {
    EXPECT_NEAR(readback[i], target[i], 1e-3);  // e^-20 of the last step is left
    EXPECT_NEAR(truth[i], target[i], 1e-3);
  }
  const auto status = cage->status();
  EXPECT_TRUE(status.output_on);
  EXPECT_TRUE(status.settled);
  EXPECT_NE(cage->status().server_heartbeat, status.server_heartbeat);
}

TEST(SupplyCage, RefusesBeyondTheLimitsBeforeWriting) {
  Bench b;
  auto cage = b.make();
  cage->set_output(true);
  const std::size_t before = b.recorders[0]->writes.size();
  const double l = cage->field_limit_nT();
  auto e = test::expect_error([&] { cage->set_field({l * 1.01, 0.0, 0.0}); });
  EXPECT_TRUE(test::contains(e.what(), "beyond the field limit")) << e.what();
  e = test::expect_error([&] { cage->set_field({NAN, 0.0, 0.0}); });
  EXPECT_TRUE(test::contains(e.what(), "nothing written")) << e.what();
  EXPECT_EQ(b.recorders[0]->writes.size(), before);
}

TEST(SupplyCage, OutputOffAndDestructionRampToZeroAndSwitchOff) {
  Bench b;
  {
    auto cage = b.make();
    cage->set_field({10000.0, 10000.0, 10000.0});
    // With the output off nothing flows yet.
    for (std::size_t i = 0; i < 3; ++i) EXPECT_EQ(b.cage->supply(i).current_setpoint_A(), 0.0);
    cage->set_output(true);
    for (std::size_t i = 0; i < 3; ++i) EXPECT_TRUE(b.cage->supply(i).output());
    cage->set_output(false);
    for (std::size_t i = 0; i < 3; ++i) {
      EXPECT_FALSE(b.cage->supply(i).output());
      EXPECT_EQ(b.cage->supply(i).current_setpoint_A(), 0.0);
    }
    cage->set_output(true);
  }
  for (std::size_t i = 0; i < 3; ++i) {
    EXPECT_FALSE(b.cage->supply(i).output());
    EXPECT_EQ(b.cage->supply(i).current_setpoint_A(), 0.0);
  }
}

}  // namespace
}  // namespace hb::cage
