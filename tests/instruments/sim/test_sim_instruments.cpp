#include <gtest/gtest.h>

#include <cmath>

#include "hb/instruments/coil_controller.hpp"
#include "hb/sim/sim_instruments.hpp"

namespace hb::sim {
namespace {

using instruments::InstrumentError;

struct Bench {
  std::unique_ptr<instruments::Clock> clock = instruments::make_virtual_clock();
  SimWorld world{SimConfig{}, *clock};
  SimCoilController coil{world};
  SimMagnetometer mag{world};
  SimPowerSwitch power{world};
};

TEST(SimCoilController, SetFieldBeyondLimitIsAnInstrumentErrorAndChangesNothing) {
  Bench b;
  b.coil.set_field({100.0, 0.0, 0.0});
  try {
    b.coil.set_field({0.0, 0.0, b.coil.field_limit_nT() + 1.0});
    ADD_FAILURE() << "accepted a setpoint beyond the limit";
  } catch (const InstrumentError& e) {
    EXPECT_EQ(e.operation(), "set_field");
    EXPECT_FALSE(e.transient());
  }
  EXPECT_THROW(b.coil.set_field({std::nan(""), 0.0, 0.0}), InstrumentError);
  EXPECT_EQ(b.world.coil.setpoint_nT(), (Vec3{100.0, 0.0, 0.0}));
}

TEST(SimCoilController, ArmedWatchdogSurvivesLongVirtualSleeps) {
  Bench b;
  b.coil.arm_watchdog(std::chrono::milliseconds(500));
  b.coil.set_field({1000.0, 0.0, 0.0});
  b.coil.set_output(true);
  b.clock->sleep_for(30.0);  // a settle wait: a real driver's timer would keep feeding
  EXPECT_FALSE(b.coil.status().any_fault);
  EXPECT_TRUE(b.coil.status().settled);
  // A hung host (the feeder stops): the controller trips 500 ms later.
  b.world.coil.set_host_feeder_running(false);
  b.clock->sleep_for(0.6);
  const auto s = b.world.coil.faults();
  EXPECT_EQ(s, static_cast<std::uint16_t>(instruments::CoilFault::watchdog));
  b.coil.disarm_watchdog();
  EXPECT_EQ(b.world.coil.watchdog_ms(), 0);
}

TEST(SimCoilController, RefusedEnableIsAPersistentInstrumentError) {
  Bench b;
  b.world.coil.set_interlock_closed(false);
  try {
    b.coil.set_output(true);
    ADD_FAILURE() << "enabled with the interlock open";
  } catch (const InstrumentError& e) {
    EXPECT_EQ(e.operation(), "set_output");
    EXPECT_FALSE(e.transient());
  }
  const auto st = b.coil.status();
  EXPECT_FALSE(st.interlock_ok);
  EXPECT_TRUE(st.any_fault);
  b.world.coil.set_interlock_closed(true);
  b.coil.reset_faults();
  EXPECT_NO_THROW(b.coil.set_output(true));
  EXPECT_TRUE(b.coil.status().output_on);
}

TEST(SimMagnetometer, ReadsAtTheConfiguredRateOnTheVirtualClock) {
  Bench b;
  b.mag.configure({10.0, instruments::OutputFormat::ascii});
  b.clock->sleep_until(5.0);
  b.mag.start_stream();
  auto first = b.mag.read(100, 1.0);
  ASSERT_EQ(first.size(), 100u);
  for (std::size_t k = 0; k < first.size(); ++k) {
    EXPECT_NEAR(first[k].t_s, 5.0 + 0.1 * k, 1e-9) << k;
  }
  const double t0 = b.clock->now_s();
  EXPECT_NEAR(t0, 5.0 + 9.9, 1e-9);  // the first reading comes at the start
  b.mag.read(100, 1.0);
  EXPECT_NEAR(b.clock->now_s() - t0, 10.0, 1e-9);  // 100 readings at 10 Hz
  EXPECT_EQ(b.mag.counters().frames, 200u);
  EXPECT_EQ(b.world.sensor.settings().rate_sps, 10);
  EXPECT_EQ(b.mag.identify().serial, "SIM-0001");
}

TEST(SimMagnetometer, RefusesARateTheSensorDoesNotOffer) {
  Bench b;
  EXPECT_THROW(b.mag.configure({15.0, instruments::OutputFormat::ascii}), InstrumentError);
  // 100 sps is offered, but ASCII at 9600 baud carries only 30 sps.
  EXPECT_THROW(b.mag.configure({100.0, instruments::OutputFormat::ascii}), InstrumentError);
  EXPECT_NO_THROW(b.mag.configure({100.0, instruments::OutputFormat::binary}));
  EXPECT_TRUE(b.world.sensor.settings().binary);
}

TEST(SimMagnetometer, SilentWhenUnpoweredThrowsAfterTheTimeout) {
  Bench b;
  b.mag.configure({10.0, instruments::OutputFormat::ascii});
  b.mag.start_stream();
  b.power.set_power(false);
  EXPECT_FALSE(b.power.power());
  const double t0 = b.clock->now_s();
  try {
    b.mag.read(5, 2.0);
    ADD_FAILURE() << "an unpowered sensor answered";
  } catch (const InstrumentError& e) {
    EXPECT_EQ(e.operation(), "read");
    EXPECT_FALSE(e.transient());
  }
  EXPECT_NEAR(b.clock->now_s() - t0, 2.0, 1e-12);
}

TEST(SimMagnetometer, PowerCycleNeedsConfigureAndStartAgain) {
  Bench b;
  b.mag.configure({10.0, instruments::OutputFormat::binary});
  b.mag.start_stream();
  b.mag.read(10, 1.0);
  const Vec3 delta_before = b.world.sensor.session_offset_nT();
  b.power.set_power(false);
  b.power.set_power(true);
  // The sensor restarted polled at factory settings: the old stream is gone.
  EXPECT_THROW(b.mag.read(1, 0.5), InstrumentError);
  EXPECT_EQ(b.world.sensor.settings().rate_sps, 20);
  EXPECT_FALSE(b.world.sensor.settings().binary);
  EXPECT_NE(b.world.sensor.session_offset_nT(), delta_before);
  b.mag.power_cycled();
  b.mag.configure({10.0, instruments::OutputFormat::ascii});
  b.mag.start_stream();
  const auto r = b.mag.read(4, 1.0);
  EXPECT_FALSE(r[0].valid);
  EXPECT_FALSE(r[1].valid);
  EXPECT_FALSE(r[2].valid);
  EXPECT_TRUE(r[3].valid);
}

}  // namespace
}  // namespace hb::sim
