#include <gtest/gtest.h>

#include <cmath>
#include <limits>

#include "hb/instruments/coil_controller.hpp"
#include "hb/sim/coil_system.hpp"

namespace hb::sim {
namespace {

using instruments::CoilFault;

constexpr auto kWatchdog = static_cast<std::uint16_t>(CoilFault::watchdog);
constexpr auto kInterlock = static_cast<std::uint16_t>(CoilFault::interlock_open);
constexpr auto kOverTemp = static_cast<std::uint16_t>(CoilFault::over_temperature);

// A noise-free coil on a virtual clock: the loop is then exact, so checks can be tight.
struct Bench {
  std::unique_ptr<instruments::Clock> clock = instruments::make_virtual_clock();
  CoilParams params = [] {
    CoilParams p;
    p.noise_nT = 0.0;
    return p;
  }();
  CoilSystem coil{params, *clock, 7};
  void enable() { coil.write_control(CoilSystem::kControlOutputEnable); }
  bool has(std::uint16_t status_bit) { return (coil.status() & status_bit) != 0; }
};

TEST(CoilSystem, StartsSafeWithRelayOn) {
  Bench b;
  EXPECT_EQ(b.coil.control(), 0);
  EXPECT_EQ(b.coil.setpoint_nT(), (Vec3{0, 0, 0}));
  EXPECT_EQ(b.coil.watchdog_ms(), 0);
  EXPECT_TRUE(b.coil.dut_power());
  EXPECT_EQ(b.coil.status(), CoilSystem::kStatusRemote | CoilSystem::kStatusInterlockOk);
}

TEST(CoilSystem, StepFollowsFirstOrderLag) {
  Bench b;
  b.enable();
  const Vec3 step{1000.0, -2000.0, 500.0};
  b.coil.set_setpoint_nT(step);
  const double tau = b.params.tau_s;
  for (double t : {0.1, tau, 1.0, 2.0}) {
    b.clock->sleep_until(t);
    const Vec3 f = b.coil.field_nT(t);
    for (std::size_t i = 0; i < 3; ++i) {
      // Remaining error of a first-order lag: step·e^{-t/τ}; noise is 0, so only rounding.
      EXPECT_NEAR(step[i] - f[i], step[i] * std::exp(-t / tau), 1e-9 * std::abs(step[i]))
          << "t=" << t << " axis " << i;
    }
  }
  // Closed loop: current = field / coil constant, voltage = current × resistance.
  b.clock->sleep_until(20.0);  // e^{-20/0.3} of the step is below 1e-20 nT
  EXPECT_NEAR(b.coil.current_A()[0], 1000.0 / 90000.0, 1e-12);
  EXPECT_NEAR(b.coil.voltage_V()[1], -2000.0 / 90000.0 * 4.0, 1e-12);
}

TEST(CoilSystem, SlewRampsTheTargetAndTheFieldLagsIt) {
  Bench b;
  b.enable();
  b.coil.set_slew_nT_per_s(1000.0);
  b.coil.set_setpoint_nT({2000.0, 0.0, 0.0});
  const double tau = b.params.tau_s, v = 1000.0;
  b.clock->sleep_until(1.0);
  // Lag of a ramp r = v·t: B = r − vτ(1 − e^{-t/τ}).
  EXPECT_NEAR(b.coil.field_nT(1.0)[0], v * 1.0 - v * tau * (1.0 - std::exp(-1.0 / tau)), 1e-9);
  EXPECT_TRUE(b.has(CoilSystem::kStatusRamping));
  EXPECT_FALSE(b.has(CoilSystem::kStatusSettled));
  // The ramp reaches 2000 at t = 2 s; the ramping bit drops then, the lag remains.
  b.clock->sleep_until(2.05);
  EXPECT_FALSE(b.has(CoilSystem::kStatusRamping));
  const double e_end = v * tau * (1.0 - std::exp(-2.0 / tau));
  EXPECT_NEAR(2000.0 - b.coil.field_nT(2.05)[0], e_end * std::exp(-0.05 / tau), 1e-9);
}

TEST(CoilSystem, SettledWhenEveryAxisIsWithinTolerance) {
  Bench b;
  b.enable();
  b.coil.set_setpoint_nT({1000.0, 0.0, 0.0});
  // 1000·e^{-t/τ} ≤ 5 nT once t ≥ τ·ln 200 = 1.589 s.
  b.clock->sleep_until(1.55);
  EXPECT_FALSE(b.has(CoilSystem::kStatusSettled));
  b.clock->sleep_until(1.63);
  EXPECT_TRUE(b.has(CoilSystem::kStatusSettled));
  b.coil.write_control(0);  // output off: never settled
  EXPECT_FALSE(b.has(CoilSystem::kStatusSettled));
  EXPECT_FALSE(b.has(CoilSystem::kStatusOutputOn));
}

TEST(CoilSystem, OutputOffDecaysToZero) {
  Bench b;
  b.enable();
  b.coil.set_setpoint_nT({0.0, 3000.0, 0.0});
  b.clock->sleep_until(20.0);
  b.coil.write_control(0);
  b.clock->sleep_until(20.0 + b.params.tau_s);
  EXPECT_NEAR(b.coil.field_nT(b.clock->now_s())[1], 3000.0 * std::exp(-1.0), 1e-6);
}

TEST(CoilSystem, DirectCurrentModeFieldIsCurrentTimesCoilConstant) {
  Bench b;
  b.coil.set_current_setpoint_A({0.05, 0.0, -0.02});
  b.coil.write_control(CoilSystem::kControlOutputEnable | CoilSystem::kControlModeCurrent);
  b.clock->sleep_until(20.0);
  const Vec3 f = b.coil.field_nT(20.0);
  EXPECT_NEAR(f[0], 0.05 * 90000.0, 1e-6);
  EXPECT_NEAR(f[2], -0.02 * 90000.0, 1e-6);
  EXPECT_THROW(b.coil.set_current_setpoint_A({2.5, 0.0, 0.0}), DeviceRefusal);
}

TEST(CoilSystem, RefusesSetpointBeyondLimitOrNotFinite) {
  Bench b;
  b.enable();
  b.coil.set_setpoint_nT({100.0, 200.0, 300.0});
  for (double bad : {100000.5, -1e6, std::numeric_limits<double>::quiet_NaN(),
                     std::numeric_limits<double>::infinity()}) {
    try {
      b.coil.set_setpoint_nT({0.0, bad, 0.0});
      ADD_FAILURE() << "accepted " << bad;
    } catch (const DeviceRefusal& e) {
      EXPECT_EQ(e.kind(), DeviceRefusal::Kind::illegal_value);
    }
    EXPECT_EQ(b.coil.setpoint_nT(), (Vec3{100.0, 200.0, 300.0}));
    EXPECT_EQ(b.coil.faults(), 0);
  }
  EXPECT_NO_THROW(b.coil.set_setpoint_nT({100000.0, -100000.0, 0.0}));  // the limit itself
}

TEST(CoilSystem, WatchdogTripsOnlyWithoutHeartbeatChange) {
  Bench b;
  b.enable();
  b.coil.set_setpoint_nT({1000.0, 0.0, 0.0});
  b.coil.set_watchdog_ms(500);
  // Fed every 200 ms for 5 s: never trips.
  std::uint16_t hb = 0;
  for (double t = 0.2; t <= 5.0; t += 0.2) {
    b.clock->sleep_until(t);
    b.coil.write_heartbeat(++hb);
  }
  EXPECT_EQ(b.coil.faults(), 0);
  // Writing the same value is no feed: trips 500 ms after the last change.
  const double last = b.clock->now_s();
  b.clock->sleep_until(last + 0.3);
  b.coil.write_heartbeat(hb);
  b.clock->sleep_until(last + 0.49);
  EXPECT_EQ(b.coil.faults(), 0);
  b.clock->sleep_until(last + 0.51);
  EXPECT_EQ(b.coil.faults(), kWatchdog);
  EXPECT_FALSE(b.has(CoilSystem::kStatusOutputOn));
  EXPECT_TRUE(b.has(CoilSystem::kStatusAnyFault));
  EXPECT_EQ(b.coil.setpoint_nT(), (Vec3{0, 0, 0}));
  EXPECT_THROW(b.enable(), DeviceRefusal);
  // Reset restarts the timer; enable then works.
  b.coil.write_control(CoilSystem::kControlFaultReset);
  EXPECT_EQ(b.coil.faults(), 0);
  EXPECT_EQ(b.coil.control() & CoilSystem::kControlFaultReset, 0);
  EXPECT_NO_THROW(b.enable());
}

TEST(CoilSystem, InterlockOpenDropsOutputUntilClosedAndReset) {
  Bench b;
  b.enable();
  b.coil.set_setpoint_nT({1000.0, 0.0, 0.0});
  b.clock->sleep_until(1.0);
  b.coil.set_interlock_closed(false);
  EXPECT_EQ(b.coil.faults(), kInterlock);
  EXPECT_FALSE(b.has(CoilSystem::kStatusOutputOn));
  EXPECT_FALSE(b.has(CoilSystem::kStatusInterlockOk));
  EXPECT_EQ(b.coil.setpoint_nT(), (Vec3{0, 0, 0}));
  try {
    b.enable();
    ADD_FAILURE() << "enabled with the interlock open";
  } catch (const DeviceRefusal& e) {
    EXPECT_EQ(e.kind(), DeviceRefusal::Kind::device_failure);
  }
  b.coil.write_control(CoilSystem::kControlFaultReset);  // the cause is still there
  EXPECT_EQ(b.coil.faults(), kInterlock);
  b.coil.set_interlock_closed(true);
  EXPECT_EQ(b.coil.faults(), kInterlock);  // latched until reset
  EXPECT_THROW(b.enable(), DeviceRefusal);
  b.coil.write_control(CoilSystem::kControlFaultReset);
  EXPECT_EQ(b.coil.faults(), 0);
  EXPECT_NO_THROW(b.enable());
  EXPECT_TRUE(b.has(CoilSystem::kStatusInterlockOk));
}

TEST(CoilSystem, LatchedFaultDropsOutputUntilReset) {
  Bench b;
  b.enable();
  b.coil.latch_fault(kOverTemp);
  EXPECT_EQ(b.coil.faults(), kOverTemp);
  EXPECT_FALSE(b.has(CoilSystem::kStatusOutputOn));
  EXPECT_THROW(b.enable(), DeviceRefusal);
  b.coil.write_control(CoilSystem::kControlFaultReset | CoilSystem::kControlOutputEnable);
  EXPECT_EQ(b.coil.faults(), 0);
  EXPECT_TRUE(b.has(CoilSystem::kStatusOutputOn));
}

TEST(CoilSystem, ServerHeartbeatCountsControlCyclesAndCanStop) {
  Bench b;
  b.clock->sleep_until(0.25);
  EXPECT_EQ(b.coil.server_heartbeat(), 25);  // one per 10 ms cycle
  b.coil.set_server_heartbeat_running(false);
  b.clock->sleep_until(1.0);
  EXPECT_EQ(b.coil.server_heartbeat(), 25);
  EXPECT_EQ(b.coil.uptime_s(), 1u);
}

TEST(CoilSystem, DutRelayCallsTheHookOnAChange) {
  Bench b;
  int calls = 0;
  b.coil.on_dut_power([&](bool on, double t_s) {
    ++calls;
    EXPECT_FALSE(on);
    EXPECT_DOUBLE_EQ(t_s, 3.0);
  });
  b.clock->sleep_until(3.0);
  b.coil.set_dut_power(false);
  b.coil.set_dut_power(false);  // no change, no call
  EXPECT_EQ(calls, 1);
  EXPECT_FALSE(b.coil.dut_power());
}

TEST(CoilSystem, ReadbackNoiseHasTheConfiguredSpread) {
  auto clock = instruments::make_virtual_clock();
  CoilParams p;  // noise 0.5 nT
  CoilSystem coil(p, *clock, 11);
  constexpr int kN = 4000;
  double sum = 0.0, sum2 = 0.0;
  for (int k = 0; k < kN; ++k) {
    const double x = coil.readback_nT()[2];
    sum += x;
    sum2 += x * x;
  }
  const double mean = sum / kN, sd = std::sqrt(sum2 / kN - mean * mean);
  // Mean within 5σ/√N, sd within 5σ/√(2N) (the sample sd's own standard error).
  EXPECT_NEAR(mean, 0.0, 5 * 0.5 / std::sqrt(kN));
  EXPECT_NEAR(sd, 0.5, 5 * 0.5 / std::sqrt(2.0 * kN));
}

}  // namespace
}  // namespace hb::sim
