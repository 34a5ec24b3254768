// The SCPI drivers against the simulators that speak their protocol, over loopback TCP, and the
// supply cage built from them.
#include <gtest/gtest.h>

#include <cmath>
#include <thread>

#include "../test_support.hpp"
#include "hb/cage/supply_cage.hpp"
#include "hb/scpi/instruments.hpp"
#include "hb/sim/scpi_server.hpp"
#include "hb/sim/supply_cage.hpp"

namespace hb::scpi {
namespace {

using namespace std::chrono_literals;

// The simulated cage in real time, its three supplies and its reference behind SCPI servers.
struct ServedCage {
  explicit ServedCage(sim::SimConfig c = {}) : config(c), cage(config, *clock) {
    supplies = sim::start_supply_servers(cage, "127.0.0.1", 0);
    reference = sim::ScpiServer::reference(cage, "127.0.0.1", 0);
    reference->start();
  }
  std::shared_ptr<Session> session(std::size_t axis) {
    return std::make_shared<Session>(TcpEndpoint{"127.0.0.1", supplies[axis]->port()},
                                     SessionOptions{}, "supply");
  }
  std::array<std::unique_ptr<instruments::CurrentSupply>, 3> drivers() {
    std::array<std::unique_ptr<instruments::CurrentSupply>, 3> out;
    for (std::size_t i = 0; i < 3; ++i) out[i] = std::make_unique<ScpiSupply>(session(i));
    return out;
  }
  std::unique_ptr<instruments::Clock> clock = instruments::make_real_clock();
  sim::SimConfig config;
  sim::SimCage cage;
  std::array<std::unique_ptr<sim::ScpiServer>, 3> supplies;
  std::unique_ptr<sim::ScpiServer> reference;
};

TEST(ScpiDriver, SuppliesAreOnConsecutivePortsAndIdentify) {
  ServedCage bench;
  EXPECT_EQ(bench.supplies[1]->port(), bench.supplies[0]->port() + 1);
  EXPECT_EQ(bench.supplies[2]->port(), bench.supplies[0]->port() + 2);
  const char* serials[] = {"SIM-PSU-X", "SIM-PSU-Y", "SIM-PSU-Z"};
  for (std::size_t i = 0; i < 3; ++i) {
    ScpiSupply s(bench.session(i));
    const auto id = s.identify();
    EXPECT_EQ(id.model, "HB-Sim BPS-3A");
    EXPECT_EQ(id.serial, serials[i]);
  }
}

TEST(ScpiDriver, MeasuredCurrentFollowsTheSetpointThroughTheCoilsLag) {
  sim::SimConfig c;
  c.cage.tau_s = 0.2;
  c.cage.current_noise_A = 0.0;
  ServedCage bench(c);
  ScpiSupply s(bench.session(0));
  s.set_output(true);
  EXPECT_TRUE(s.output());
  const double t0 = bench.clock->now_s();
  s.set_current_A(1.5);
  EXPECT_DOUBLE_EQ(s.current_setpoint_A(), 1.5);
  std::this_thread::sleep_for(100ms);
  const double measured = s.measure_current_A();
  const double t = bench.clock->now_s() - t0;
  // First-order lag: I(t) = I_set (1 − exp(−t/τ)), with t bracketed by the two clock reads.
  EXPECT_LE(measured, 1.5 * (1.0 - std::exp(-t / 0.2)) + 1e-9);
  EXPECT_GT(measured, 1.5 * (1.0 - std::exp(-0.1 / 0.2)) - 1e-9);
  std::this_thread::sleep_for(1500ms);  // > 7 τ
  EXPECT_NEAR(s.measure_current_A(), 1.5, 1.5 * 1e-3);
  // Terminal voltage at steady state: R·I (4 Ω by default).
  EXPECT_NEAR(s.measure_voltage_V(), 4.0 * 1.5, 1e-9);
}

TEST(ScpiDriver, ARefusedSettingNamesTheCommandAndChangesNothing) {
  ServedCage bench;
  ScpiSupply s(bench.session(1));
  s.set_current_A(0.25);
  const auto e = test::expect_error([&] { s.set_current_A(5.0); });
  EXPECT_FALSE(e.transient());
  EXPECT_TRUE(test::contains(e.what(), "'CURR 5' refused by the device: -222")) << e.what();
  EXPECT_DOUBLE_EQ(s.current_setpoint_A(), 0.25);
}

TEST(ScpiDriver, ADroppedLinkIsReconnectedAndCounted) {
  ServedCage bench;
  auto session = bench.session(2);
  ScpiSupply s(session);
  s.set_current_A(0.5);
  bench.supplies[2]->drop_connections();
  EXPECT_DOUBLE_EQ(s.current_setpoint_A(), 0.5);
  EXPECT_EQ(session->generation(), 2u);
  EXPECT_GE(session->counters().transient_failures, 1u);
}

TEST(ScpiDriver, ReferenceReadsTheCagesFieldInNanotesla) {
  sim::SimConfig c;
  c.reference.noise_nT = 0.0;
  ServedCage bench(c);
  ScpiReferenceMagnetometer ref(std::make_shared<Session>(
      TcpEndpoint{"127.0.0.1", bench.reference->port()}, SessionOptions{}, "reference"));
  EXPECT_EQ(ref.identify().serial, "SIM-REF-0001");
  // All supplies at 0 A: the reference reads the ambient field.
  const auto b = ref.read_field_nT();
  for (std::size_t i = 0; i < 3; ++i) EXPECT_NEAR(b[i], c.cage.ambient_nT[i], 1e-6);
}

TEST(ScpiDriver, TheCageTakesOverSuppliesLeftEnergisedAndDrivesTheField) {
  sim::SimConfig c;
  c.cage.current_noise_A = 0.0;
  c.cage.tau_s = 0.01;
  ServedCage bench(c);
  // What a host killed mid-run leaves: outputs on, currents flowing.
  for (std::size_t i = 0; i < 3; ++i) {
    bench.cage.supply(i).set_current_setpoint_A(0.2 * static_cast<double>(i + 1));
    bench.cage.supply(i).set_output(true);
  }
  cage::CageLimits limits;
  limits.ramp_A_per_s = 10.0;
  const cage::CageCalibration cal{c.cage.coil_matrix_nT_per_A, c.cage.ambient_nT};
  {
    cage::SupplyCage cage(bench.drivers(), cal, limits, *bench.clock);
    for (std::size_t i = 0; i < 3; ++i) {
      EXPECT_FALSE(bench.cage.supply(i).output()) << i;
      EXPECT_EQ(bench.cage.supply(i).current_setpoint_A(), 0.0) << i;
    }
    const instruments::Vec3 target{1000.0, -2000.0, 3000.0};
    cage.set_field(target);
    cage.set_output(true);
    std::this_thread::sleep_for(150ms);  // 15 τ
    const auto readback = cage.read_field();
    const auto truth = bench.cage.field_nT(bench.clock->now_s());
    for (std::size_t i = 0; i < 3; ++i) {
      EXPECT_NEAR(readback[i], target[i], 0.5) << i;
      EXPECT_NEAR(truth[i], target[i], 0.5) << i;
    }
    EXPECT_TRUE(cage.status().output_on);
  }
  // Destroyed: every supply at 0 A and off.
  for (std::size_t i = 0; i < 3; ++i) {
    EXPECT_FALSE(bench.cage.supply(i).output()) << i;
    EXPECT_EQ(bench.cage.supply(i).current_setpoint_A(), 0.0) << i;
  }
}

TEST(ScpiDriver, ASilentSupplyDoesNotKeepTheOthersFromTheSafeState) {
  sim::SimConfig c;
  c.cage.tau_s = 0.01;
  ServedCage bench(c);
  cage::CageLimits limits;
  limits.ramp_A_per_s = 20.0;
  const cage::CageCalibration cal{c.cage.coil_matrix_nT_per_A, c.cage.ambient_nT};
  auto drivers = bench.drivers();
  cage::SupplyCage cage(std::move(drivers), cal, limits, *bench.clock);
  cage.set_field({0.0, 0.0, 0.0});
  cage.set_output(true);
  for (std::size_t i = 0; i < 3; ++i) ASSERT_TRUE(bench.cage.supply(i).output()) << i;
  bench.supplies[1]->stop();  // supply y goes away: refused connections from now on
  const auto e = test::expect_error([&] { cage.set_output(false); });
  EXPECT_TRUE(e.transient()) << e.what();
  EXPECT_TRUE(test::contains(e.what(), "supply scpi://127.0.0.1:")) << e.what();
  for (std::size_t i : {0u, 2u}) {
    EXPECT_FALSE(bench.cage.supply(i).output()) << i;
    EXPECT_EQ(bench.cage.supply(i).current_setpoint_A(), 0.0) << i;
  }
  EXPECT_TRUE(bench.cage.supply(1).output());  // what the bench could not reach keeps its state
  bench.supplies[1]->start();                  // back (same port): the next safe state works
  EXPECT_NO_THROW(cage.safe_state());
  EXPECT_FALSE(bench.cage.supply(1).output());
}

}  // namespace
}  // namespace hb::scpi
