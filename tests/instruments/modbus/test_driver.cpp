// The Modbus driver against the simulator's server over real loopback TCP.
#include <gtest/gtest.h>
#include <modbus/modbus.h>
#include <netinet/in.h>
#include <sys/select.h>
#include <sys/socket.h>
#include <unistd.h>

#include <cmath>
#include <limits>
#include <thread>

#include "../test_support.hpp"
#include "hb/modbus/packing.hpp"
#include "hb/modbus/register_map.hpp"
#include "sim_fixture.hpp"

namespace hb::modbus {
namespace {

using instruments::CoilFault;
using instruments::InstrumentError;
using instruments::Vec3;
using std::chrono::milliseconds;
using testing::RawClient;
using testing::SimServerTest;
using testing::wait_until;

constexpr auto kWatchdogFault = static_cast<std::uint16_t>(CoilFault::watchdog);

using hb::test::contains;
using hb::test::expect_error;

using DriverTest = SimServerTest;

TEST_F(DriverTest, IdentifyReadsModelSerialAndProtocolVersion) {
  auto coil = driver();
  const auto id = coil->identify();
  EXPECT_EQ(id.model, "VMS-12");
  EXPECT_EQ(id.serial, "SIM-VMS12-0001");
  EXPECT_EQ(id.firmware, "protocol 1.0");
  EXPECT_DOUBLE_EQ(coil->field_limit_nT(), 100000.0);
}

// A third-party server speaking a newer major version: plain libmodbus, one connection.
TEST(DriverProtocol, RefusesAProtocolMajorVersionOtherThanOne) {
  modbus_t* srv = modbus_new_tcp("127.0.0.1", 0);
  modbus_mapping_t* map = modbus_mapping_new(1, 2, kHoldingEnd, kInputEnd);
  map->tab_input_registers[addr(Input::protocol_version)] = 0x0200;
  const int listener = modbus_tcp_listen(srv, 1);
  ASSERT_GE(listener, 0) << modbus_strerror(errno);
  sockaddr_in bound{};
  socklen_t len = sizeof bound;
  getsockname(listener, reinterpret_cast<sockaddr*>(&bound), &len);
  std::thread serve([&] {
    fd_set set;
    FD_ZERO(&set);
    FD_SET(listener, &set);
    timeval limit{3, 0};  // bounded: the test fails rather than hangs without a client
    if (select(listener + 1, &set, nullptr, nullptr, &limit) != 1) return;
    int s = listener;
    if (modbus_tcp_accept(srv, &s) < 0) return;
    std::uint8_t req[MODBUS_TCP_MAX_ADU_LENGTH];
    for (int n; (n = modbus_receive(srv, req)) > 0;) modbus_reply(srv, req, n, map);
  });
  auto clock = instruments::make_real_clock();
  {
    ModbusCoilController coil(TcpEndpoint{"127.0.0.1", ntohs(bound.sin_port), 1}, *clock);
    const auto e = expect_error([&] { coil.identify(); });
    EXPECT_EQ(e.operation(), "identify");
    EXPECT_TRUE(contains(e.detail(), "protocol_version 2.0 is not supported")) << e.what();
    EXPECT_FALSE(e.transient());
  }
  serve.join();
  ::close(listener);
  modbus_close(srv);
  modbus_mapping_free(map);
  modbus_free(srv);
}

TEST_F(DriverTest, SetFieldReachesTheCoilsAndTheReadbackSettles) {
  auto coil = driver();
  coils_.set_settle_tolerance_nT(50.0);  // settles in about a second with tau 0.3 s
  coil->set_output(true);
  const Vec3 target{500.0, -750.5, 125.25};
  coil->set_field(target);
  EXPECT_EQ(coils_.setpoint_nT(), target);  // float-exact values arrive unchanged
  ASSERT_TRUE(wait_until(
      *clock_, [&] { return coil->status().settled; }, 3.0));
  const Vec3 field = coil->read_field();
  for (int i = 0; i < 3; ++i) EXPECT_NEAR(field[i], target[i], 50.0) << i;
  const auto status = coil->status();
  EXPECT_TRUE(status.output_on);
  EXPECT_TRUE(status.interlock_ok);
  EXPECT_FALSE(status.any_fault);
  const Vec3 current = coil->read_current_A();
  EXPECT_NEAR(current[0], 500.0 / 90000.0, 0.001);  // 90 000 nT/A (docs/simulation.md)
}

TEST_F(DriverTest, LimitAndFinitenessAreCheckedBeforeAnyWrite) {
  auto coil = driver();
  coil->set_field({100.0, 200.0, 300.0});
  const Vec3 before = coils_.setpoint_nT();
  const auto requests_before = server_.requests();
  for (const Vec3& bad : {Vec3{0.0, 100000.5, 0.0}, Vec3{-150000.0, 0.0, 0.0},
                          Vec3{0.0, 0.0, std::numeric_limits<double>::quiet_NaN()},
                          Vec3{std::numeric_limits<double>::infinity(), 0.0, 0.0}}) {
    const auto e = expect_error([&] { coil->set_field(bad); });
    EXPECT_EQ(e.operation(), "set_field");
    EXPECT_TRUE(contains(e.detail(), "nothing written")) << e.what();
    EXPECT_FALSE(e.transient());
  }
  EXPECT_EQ(server_.requests(), requests_before) << "the server saw none of them";
  EXPECT_EQ(coils_.setpoint_nT(), before);
  coil->set_field({100000.0, -100000.0, 0.0});  // the limit itself is allowed
  EXPECT_EQ(coils_.setpoint_nT(), (Vec3{100000.0, -100000.0, 0.0}));
}

TEST_F(DriverTest, ServerAnswersException03ForARawSetpointBeyondTheLimit) {
  RawClient raw(server_.port());
  const Words6 beyond = pack_vec3_float32({0.0, 150000.0, 0.0});
  EXPECT_EQ(modbus_write_registers(raw.get(), 0, 6, beyond.data()), -1);
  EXPECT_EQ(errno, EMBXILVAL);
  const Words6 nan = pack_vec3_float32({std::numeric_limits<double>::quiet_NaN(), 0.0, 0.0});
  EXPECT_EQ(modbus_write_registers(raw.get(), 0, 6, nan.data()), -1);
  EXPECT_EQ(errno, EMBXILVAL);
  EXPECT_EQ(coils_.setpoint_nT(), (Vec3{0.0, 0.0, 0.0}));
  const Words6 fine = pack_vec3_float32({1.0, -2.5, 100000.0});
  EXPECT_EQ(modbus_write_registers(raw.get(), 0, 6, fine.data()), 6);
  EXPECT_EQ(coils_.setpoint_nT(), (Vec3{1.0, -2.5, 100000.0}));
}

TEST_F(DriverTest, OutsideTheMapIsException02AndTheDriverSaysWhere) {
  RawClient raw(server_.port());
  std::uint16_t regs[64];
  std::uint8_t bits[4];
  const auto refused = [&](int rc) { return rc == -1 && errno == EMBXILADD; };
  EXPECT_TRUE(refused(modbus_read_registers(raw.get(), 15, 1, regs)));  // gap
  EXPECT_TRUE(refused(modbus_read_registers(raw.get(), 0, 16, regs)));  // covers the gap
  EXPECT_TRUE(refused(modbus_read_registers(raw.get(), 22, 1, regs)));
  EXPECT_TRUE(refused(modbus_read_registers(raw.get(), 31, 1, regs)));
  EXPECT_TRUE(refused(modbus_read_registers(raw.get(), 44, 1, regs)));
  EXPECT_TRUE(refused(modbus_read_registers(raw.get(), 40, 5, regs)));
  EXPECT_TRUE(refused(modbus_read_input_registers(raw.get(), 40, 1, regs)));
  EXPECT_TRUE(refused(modbus_read_input_registers(raw.get(), 30, 11, regs)));
  EXPECT_TRUE(refused(modbus_read_bits(raw.get(), 1, 1, bits)));
  EXPECT_TRUE(refused(modbus_read_input_bits(raw.get(), 2, 1, bits)));
  EXPECT_TRUE(refused(modbus_write_bit(raw.get(), 1, 1)));
  EXPECT_TRUE(refused(modbus_write_register(raw.get(), 13, 0)));  // read-only field limit
  EXPECT_TRUE(refused(modbus_write_register(raw.get(), 15, 0)));
  // Everything inside the map answers.
  EXPECT_EQ(modbus_read_registers(raw.get(), 0, 15, regs), 15);
  EXPECT_EQ(modbus_read_registers(raw.get(), 16, 6, regs), 6);
  EXPECT_EQ(modbus_read_registers(raw.get(), 32, 12, regs), 12);
  EXPECT_EQ(unpack_float32(regs[0], regs[1]), 90000.0f);  // coil constant x
  EXPECT_EQ(modbus_read_input_registers(raw.get(), 0, 40, regs), 40);
  EXPECT_EQ(modbus_read_input_bits(raw.get(), 0, 2, bits), 2);
  EXPECT_EQ(bits[0], 1);  // interlock closed
  EXPECT_EQ(bits[1], 1);  // e-stop released

  auto coil = driver();
  try {
    coil->connection()->read_holding_registers("probe", 15, 1);
    ADD_FAILURE() << "HR 15 answered";
  } catch (const ModbusError& e) {
    EXPECT_EQ(e.exception_code(), 2);
    EXPECT_FALSE(e.transient());
    EXPECT_EQ(e.operation(), "probe");
    EXPECT_TRUE(contains(e.detail(), "FC03 read HR 15")) << e.what();
    EXPECT_TRUE(contains(e.detail(), "Illegal data address")) << e.what();
  }
}

TEST_F(DriverTest, Fc06WritesHalfAFloatOverlaidOnTheOtherHalf) {
  coils_.set_setpoint_nT({0.0, 500.0, 0.0});
  RawClient raw(server_.port());
  ASSERT_EQ(modbus_write_register(raw.get(), 0, 0x3F80), 1);  // x: 0x3F80 0x0000 = 1.0
  EXPECT_EQ(coils_.setpoint_nT(), (Vec3{1.0, 500.0, 0.0}));
  ASSERT_EQ(modbus_write_register(raw.get(), 5, 0x5000), 1);  // z low word, high still 0
  EXPECT_EQ(coils_.setpoint_nT()[2], static_cast<double>(unpack_float32(0x0000, 0x5000)));
  EXPECT_EQ(modbus_write_register(raw.get(), 2, 0x7FC0), -1);  // y high word to NaN
  EXPECT_EQ(errno, EMBXILVAL);
  EXPECT_EQ(coils_.setpoint_nT()[1], 500.0);
}

TEST_F(DriverTest, OutputEnableRefusedWhileTheInterlockIsOpen) {
  auto coil = driver();
  coils_.set_interlock_closed(false);
  const auto e = expect_error([&] { coil->set_output(true); });
  EXPECT_EQ(e.operation(), "set_output");
  EXPECT_TRUE(contains(e.detail(), "output enable refused: fault latched or interlock open"))
      << e.what();
  EXPECT_TRUE(contains(e.detail(), "interlock open")) << e.what();
  EXPECT_FALSE(e.transient());
  EXPECT_FALSE(coil->status().output_on);
  EXPECT_FALSE(coil->status().interlock_ok);

  coils_.set_interlock_closed(true);
  coil->reset_faults();
  EXPECT_EQ(coil->status().faults, 0);
  coil->set_output(true);
  EXPECT_TRUE(coil->status().output_on);
  coil->set_output(false);
  EXPECT_FALSE(coil->status().output_on);
}

TEST_F(DriverTest, WatchdogTripsWhenARawClientArmsItAndStopsFeeding) {
  coils_.write_control(sim::CoilSystem::kControlOutputEnable);
  RawClient raw(server_.port());
  const double armed_s = clock_->now_s();
  ASSERT_EQ(modbus_write_register(raw.get(), addr(Holding::watchdog_ms), 200), 1);
  std::uint16_t st[2];
  ASSERT_EQ(modbus_read_input_registers(raw.get(), addr(Input::status), 2, st), 2);
  EXPECT_EQ(st[0] & kStatusAnyFault, 0) << "not tripped at once";
  EXPECT_NE(st[0] & kStatusOutputOn, 0);
  ASSERT_TRUE(wait_until(
      *clock_,
      [&] {
        modbus_read_input_registers(raw.get(), addr(Input::status), 2, st);
        return (st[1] & kWatchdogFault) != 0;
      },
      2.0));
  EXPECT_GE(clock_->now_s() - armed_s, 0.2);
  EXPECT_NE(st[0] & kStatusAnyFault, 0);
  EXPECT_EQ(st[0] & kStatusOutputOn, 0);
}

TEST_F(DriverTest, ArmedDriverKeepsTheControllerAliveUntilDisarmed) {
  auto coil = driver();
  coil->set_output(true);
  coil->arm_watchdog(milliseconds{200});
  EXPECT_EQ(coils_.watchdog_ms(), 200);
  // Three watchdog periods with no other traffic: only the feeder keeps it alive.
  clock_->sleep_for(0.6);
  const auto status = coil->status();
  EXPECT_EQ(status.faults & kWatchdogFault, 0);
  EXPECT_TRUE(status.output_on);
  EXPECT_GE(coil->heartbeats_sent(), 6u);  // fed every 50 ms
  EXPECT_EQ(coil->heartbeat_failures(), 0u);
  coil->disarm_watchdog();
  EXPECT_EQ(coils_.watchdog_ms(), 0);
  const auto sent = coil->heartbeats_sent();
  clock_->sleep_for(0.1);
  EXPECT_EQ(coil->heartbeats_sent(), sent) << "the feeder stopped";
}

TEST_F(DriverTest, DestroyingAnArmedDriverLeavesTheWatchdogToTrip) {
  {
    auto coil = driver();
    coil->set_output(true);
    coil->arm_watchdog(milliseconds{150});
  }
  EXPECT_EQ(coils_.watchdog_ms(), 150);
  ASSERT_TRUE(wait_until(
      *clock_, [&] { return (coils_.faults() & kWatchdogFault) != 0; }, 2.0));
  EXPECT_EQ(coils_.status() & kStatusOutputOn, 0);
}

TEST_F(DriverTest, PersistentHeartbeatFailureIsCountedAndSurfaced) {
  auto coil = driver(milliseconds{100});
  coil->arm_watchdog(milliseconds{200});
  coil->set_output(true);
  server_.refuse_connections(true);
  server_.drop_connections();
  ASSERT_TRUE(wait_until(
      *clock_, [&] { return (coils_.faults() & kWatchdogFault) != 0; }, 3.0));
  EXPECT_GE(coil->heartbeat_failures(), 3u);
  server_.refuse_connections(false);
  const auto sent = coil->heartbeats_sent();
  ASSERT_TRUE(wait_until(
      *clock_, [&] { return coil->heartbeats_sent() > sent; }, 2.0));
  const auto e = expect_error([&] { coil->status(); });
  EXPECT_EQ(e.operation(), "watchdog heartbeat");
  EXPECT_TRUE(contains(e.detail(), "may have tripped")) << e.what();
  EXPECT_TRUE(contains(e.detail(), "HR 8")) << e.what();
  // Thrown once: the caller can now see the trip and recover.
  const auto status = coil->status();
  EXPECT_NE(status.faults & kWatchdogFault, 0);
  EXPECT_FALSE(status.output_on);
  coil->disarm_watchdog();
  coil->reset_faults();
  EXPECT_EQ(coil->status().faults, 0);
}

TEST_F(DriverTest, DutRelaySharesTheControllersConnection) {
  auto coil = driver();
  ModbusPowerSwitch relay(coil->connection());
  EXPECT_TRUE(relay.power());
  relay.set_power(false);
  EXPECT_FALSE(coils_.dut_power());
  EXPECT_FALSE(relay.power());
  relay.set_power(true);
  EXPECT_TRUE(coils_.dut_power());
  coil->identify();
  EXPECT_EQ(coil->connection()->counters().connects, 1u) << "one link for both";
}

TEST_F(DriverTest, ServesTwoClientsAtOnce) {
  auto a = driver();
  auto b = driver();
  a->identify();
  b->identify();  // a stays connected: a one-client server would leave b unanswered
  EXPECT_EQ(server_.clients(), 2u);
  for (int i = 0; i < 5; ++i) {
    a->set_field({1000.0 * i, 0.0, 0.0});
    EXPECT_EQ(b->status().any_fault, false);
  }
  EXPECT_EQ(coils_.setpoint_nT()[0], 4000.0);
  EXPECT_EQ(a->connection()->counters().transient_failures, 0u);
  EXPECT_EQ(b->connection()->counters().transient_failures, 0u);
}

TEST_F(DriverTest, DroppedConnectionIsReconnectedAndRetriedOnce) {
  auto coil = driver();
  coil->identify();
  server_.drop_connections();
  EXPECT_NO_THROW(coil->read_field());
  const auto c = coil->connection()->counters();
  EXPECT_EQ(c.connects, 2u);
  EXPECT_EQ(c.transient_failures, 1u);
  EXPECT_EQ(c.retries, 1u);
}

TEST_F(DriverTest, VanishedServerGivesABoundedTransientErrorThenReconnects) {
  auto coil = driver(milliseconds{300});
  coil->identify();
  EXPECT_DOUBLE_EQ(coil->field_limit_nT(), 100000.0);
  server_.stop();
  const double t0 = clock_->now_s();
  const auto e = expect_error([&] { coil->read_field(); });
  EXPECT_LT(clock_->now_s() - t0, 2 * 0.3 + 0.2) << "bounded by the retry policy";
  EXPECT_TRUE(e.transient());
  EXPECT_EQ(e.operation(), "read_field");
  EXPECT_TRUE(contains(e.detail(), "FC04 read IR 0-5")) << e.what();
  EXPECT_TRUE(contains(e.detail(), "Connection refused")) << e.what();
  EXPECT_TRUE(contains(e.what(), "modbus-tcp://127.0.0.1:")) << "names the instrument";

  server_.start();  // the same port again
  EXPECT_NO_THROW(coil->read_field());
  const auto requests = server_.requests();
  coil->field_limit_nT();
  EXPECT_EQ(server_.requests(), requests + 1) << "the limit is re-read after a reconnect";
  coil->field_limit_nT();
  EXPECT_EQ(server_.requests(), requests + 1) << "and cached again";
}

TEST_F(DriverTest, LateReplyTimesOutWithinTheTimeout) {
  auto coil = driver(milliseconds{100});
  coil->identify();
  server_.set_response_delay(milliseconds{400});
  const double t0 = clock_->now_s();
  const auto e = expect_error([&] { coil->status(); });
  EXPECT_LT(clock_->now_s() - t0, 2 * 0.1 + 0.3);
  EXPECT_TRUE(e.transient());
  EXPECT_TRUE(contains(e.detail(), "FC04 read IR 18-20")) << e.what();
  EXPECT_TRUE(contains(e.detail(), "timed out")) << e.what();
  server_.set_response_delay(milliseconds{0});
  // The server still owes the delayed requests it had queued: bounded catch-up.
  EXPECT_TRUE(wait_until(
      *clock_,
      [&] {
        try {
          coil->status();
          return true;
        } catch (const InstrumentError&) {
          return false;
        }
      },
      3.0));
}

}  // namespace
}  // namespace hb::modbus

namespace hb::modbus {
namespace {

TEST_F(DriverTest, EnablingTheOutputLeavesADirectCurrentModeSomeoneElseSet) {
  // Another client left the controller in direct-current mode with 1.5 A on x
  // (135 000 nT at 90 000 nT/A): enabling through the driver must not drive that current.
  coils_.set_current_setpoint_A({1.5, 0.0, 0.0});
  coils_.write_control(sim::CoilSystem::kControlModeCurrent);
  auto coil = driver();
  coil->set_field({1000.0, 0.0, 0.0});
  coil->set_output(true);
  EXPECT_EQ(coils_.control() & sim::CoilSystem::kControlModeCurrent, 0);
  EXPECT_TRUE(coil->status().output_on);
  coil->set_output(false);
}

}  // namespace
}  // namespace hb::modbus
