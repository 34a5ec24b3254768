// The simulated chamber's physics on the virtual clock: the ramp, the air's lag behind it, the
// DUT's lag behind the air; and the sensor's temperature coefficients seen through it.
#include <gtest/gtest.h>

#include <cmath>

#include "hb/instruments/clock.hpp"
#include "hb/sim/chamber_model.hpp"
#include "hb/sim/sensor_model.hpp"

namespace hb::sim {
namespace {

ChamberParams quiet() {
  ChamberParams p;
  p.noise_C = 0.0;
  p.tau_s = 100.0;
  p.dut_tau_s = 400.0;
  p.ramp_C_per_min = 2.0;
  return p;
}

TEST(ChamberModel, TheWorkingSetpointRampsAtTheRate) {
  auto clock = instruments::make_virtual_clock();
  ChamberModel c(quiet(), *clock, 1);
  c.set_setpoint_C(63.0);  // 40 °C above the room: 20 min at 2 °C/min
  c.set_running(true);
  clock->sleep_for(600.0);
  EXPECT_NEAR(c.reading().working_setpoint_C, 43.0, 1e-6);
  EXPECT_TRUE(c.status().ramping);
  clock->sleep_for(700.0);
  EXPECT_EQ(c.reading().working_setpoint_C, 63.0);
  EXPECT_FALSE(c.status().ramping);
}

TEST(ChamberModel, TheAirLagsTheRampAndTheDutLagsTheAir) {
  auto clock = instruments::make_virtual_clock();
  ChamberModel c(quiet(), *clock, 1);
  c.set_ramp_rate_C_per_min(0.0);  // a step: the lags alone
  c.set_setpoint_C(33.0);
  c.set_running(true);
  clock->sleep_for(100.0);  // one air time constant
  const auto r = c.reading();
  // A first-order lag reaches 1 - 1/e of a step after tau (the integration's 1 s steps are
  // exact for a held input).
  EXPECT_NEAR(r.air_C, 23.0 + 10.0 * (1.0 - std::exp(-1.0)), 0.05);
  EXPECT_LT(r.dut_C, r.air_C);
  EXPECT_GT(r.dut_C, 23.0);
  // Two lags in series (100 s and 400 s) after 3000 s: within a few mK of the step.
  clock->sleep_for(2900.0);
  const double a = 400.0 / 300.0, b = 100.0 / 300.0;  // the two-pole step response's weights
  const double expected =
      23.0 + 10.0 * (1.0 - a * std::exp(-3000.0 / 400.0) + b * std::exp(-3000.0 / 100.0));
  EXPECT_NEAR(c.dut_C(clock->now_s()), expected, 0.02);
  EXPECT_TRUE(c.status().at_setpoint);
}

TEST(ChamberModel, StoppedItDriftsBackToTheRoom) {
  auto clock = instruments::make_virtual_clock();
  ChamberModel c(quiet(), *clock, 1);
  c.set_ramp_rate_C_per_min(0.0);
  c.set_setpoint_C(-20.0);
  c.set_running(true);
  clock->sleep_for(3000.0);
  EXPECT_NEAR(c.air_C(clock->now_s()), -20.0, 0.01);
  c.set_running(false);
  clock->sleep_for(3000.0);
  EXPECT_NEAR(c.air_C(clock->now_s()), 23.0, 0.01);
}

TEST(ChamberModel, AnAlarmStopsItAndRefusesARun) {
  auto clock = instruments::make_virtual_clock();
  ChamberModel c(quiet(), *clock, 1);
  c.set_running(true);
  c.latch_alarm(static_cast<std::uint16_t>(instruments::ChamberAlarm::high_limit));
  EXPECT_FALSE(c.status().running);
  EXPECT_THROW(c.set_running(true), DeviceRefusal);
  c.reset_alarms();
  c.set_running(true);
  EXPECT_TRUE(c.status().running);
  EXPECT_THROW(c.set_setpoint_C(500.0), DeviceRefusal);
}

TEST(SimChamber, NarrowsTheRangeToTheLimits) {
  auto clock = instruments::make_virtual_clock();
  ChamberModel c(quiet(), *clock, 1);
  SimChamber chamber(c, {-40.0, 85.0});
  EXPECT_EQ(chamber.setpoint_range_C().min_C, -40.0);
  EXPECT_THROW(chamber.set_setpoint_C(-50.0), instruments::InstrumentError);
  EXPECT_EQ(c.setpoint_C(), 23.0);
  chamber.set_setpoint_C(-40.0);
  EXPECT_EQ(c.setpoint_C(), -40.0);
}

// The sensor's offset and scale move with its own temperature as the tempco says.
TEST(SensorTempco, OffsetAndScaleAreLinearInTheSensorsTemperature) {
  SensorTruth truth;
  truth.noise_nT = 0.0;
  truth.session_sigma_nT = 0.0;
  truth.quantize = false;
  truth.tempco.offset_nT_per_C = {2.0, -1.0, 0.5};
  truth.tempco.scale_ppm_per_C = {300.0, -200.0, 100.0};
  truth.tempco.T_ref_C = 20.0;
  const Vec3 field{50000.0, 0.0, 0.0};
  double temperature_C = 20.0;
  SensorModel sensor(
      truth, [&](double) { return field; }, 1);
  sensor.set_temperature_source([&](double) { return temperature_C; });
  for (int i = 0; i < SensorModel::kInvalidAfterPulse; ++i) sensor.sample(0.0);
  const Vec3 at_ref = sensor.sample(1.0).field_nT;
  temperature_C = 60.0;  // 40 °C above T_ref
  const Vec3 warm = sensor.sample(2.0).field_nT;
  for (std::size_t i = 0; i < 3; ++i) {
    const double Bx_term = truth.A[i][0] * field[0];
    const double expected = truth.tempco.offset_nT_per_C[i] * 40.0 +
                            Bx_term * truth.tempco.scale_ppm_per_C[i] * 1e-6 * 40.0;
    EXPECT_NEAR(warm[i] - at_ref[i], expected, 1e-6) << "axis " << i;
  }
}

TEST(SensorTempco, TheWorldsSensorFollowsTheChambersDut) {
  SimConfig config;
  config.sensor.noise_nT = 0.0;
  config.sensor.session_sigma_nT = 0.0;
  config.sensor.quantize = false;
  config.sensor.tempco.offset_nT_per_C = {10.0, 0.0, 0.0};
  config.sensor.tempco.T_ref_C = 23.0;
  config.chamber = quiet();
  config.chamber.ramp_C_per_min = 0.0;
  auto clock = instruments::make_virtual_clock();
  SimWorld world(config, *clock);
  for (int i = 0; i < SensorModel::kInvalidAfterPulse; ++i) world.sensor.sample(0.0);
  const double x_room = world.sensor.sample(0.0).field_nT[0];
  world.chamber.set_setpoint_C(43.0);
  world.chamber.set_running(true);
  clock->sleep_for(10000.0);
  const double dut = world.chamber.dut_C(clock->now_s());
  EXPECT_NEAR(dut, 43.0, 0.01);
  // Within the coils' residual noise at zero (0.5 nT rms on each reading).
  EXPECT_NEAR(world.sensor.sample(clock->now_s()).field_nT[0] - x_room, 10.0 * (dut - 23.0), 3.0);
}

}  // namespace
}  // namespace hb::sim
