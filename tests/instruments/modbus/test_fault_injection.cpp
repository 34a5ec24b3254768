// Scheduled faults in the Modbus server, seen by the real driver over loopback: transient
// failures are retried on a fresh connection (counted), a Modbus exception is not.
#include <gtest/gtest.h>
#include <modbus/modbus.h>

#include <memory>

#include "hb/modbus/register_map.hpp"
#include "sim_fixture.hpp"

namespace hb::modbus {
namespace {

using instruments::CoilFault;
using sim::FaultKind;
using sim::FaultSchedule;
using sim::FaultSpec;
using std::chrono::milliseconds;
using testing::RawClient;
using testing::wait_until;

FaultSpec at_request(FaultKind kind, std::uint64_t n, std::uint64_t count = 1) {
  FaultSpec f;
  f.kind = kind;
  f.at_request = n;
  f.count = count;
  return f;
}

FaultSpec at_s(FaultKind kind, double t, std::optional<double> for_s = std::nullopt) {
  FaultSpec f;
  f.kind = kind;
  f.at_s = t;
  f.for_s = for_s;
  return f;
}

class FaultInjectionTest : public testing::SimServerTest {
 protected:
  // The driver connects first, so request 1 of the schedule is the driver's next request.
  std::shared_ptr<FaultSchedule> schedule(std::vector<FaultSpec> faults) {
    coil_->read_field();
    auto s = std::make_shared<FaultSchedule>(std::move(faults));
    server_.set_fault_schedule(s, *clock_);
    return s;
  }
  ConnectionCounters counters() const { return coil_->connection()->counters(); }

  // The driver's default: 500 ms per request, one retry.
  std::unique_ptr<ModbusCoilController> coil_ =
      std::make_unique<ModbusCoilController>(endpoint(), *clock_);
};

TEST_F(FaultInjectionTest, DroppedConnectionIsRetriedOnAFreshOne) {
  const auto s = schedule({at_request(FaultKind::drop_connection, 1)});
  const auto before = counters();
  coils_.set_setpoint_nT({0.0, 0.0, 0.0});
  EXPECT_NO_THROW(coil_->read_field());
  const auto after = counters();
  EXPECT_EQ(after.retries - before.retries, 1u);
  EXPECT_EQ(after.transient_failures - before.transient_failures, 1u);
  EXPECT_EQ(after.connects - before.connects, 1u);
  EXPECT_EQ(s->fired(0), 1u);
  EXPECT_EQ(s->requests(), 2u);  // the dropped one and its retry
}

TEST_F(FaultInjectionTest, DropsBeyondTheRetryBoundAreATransientError) {
  schedule({at_request(FaultKind::drop_connection, 1, 2)});
  try {
    coil_->read_field();
    ADD_FAILURE() << "two drops in a row were hidden";
  } catch (const ModbusError& e) {
    EXPECT_TRUE(e.transient());
    EXPECT_FALSE(e.exception_code());
  }
  EXPECT_NO_THROW(coil_->read_field());  // the fault's count is spent
}

TEST_F(FaultInjectionTest, LateReplyBeyondTheTimeoutIsRetried) {
  const auto s = schedule({[] {
    FaultSpec f = at_request(FaultKind::late_reply, 1);
    f.delay_ms = 800;
    return f;
  }()});
  const auto before = counters();
  const double t0 = clock_->now_s();
  EXPECT_NO_THROW(coil_->read_field());
  const double elapsed = clock_->now_s() - t0;
  const auto after = counters();
  EXPECT_EQ(after.retries - before.retries, 1u);
  EXPECT_EQ(after.transient_failures - before.transient_failures, 1u);
  // The first attempt times out at 0.5 s; the retry waits for the loop to finish the delay.
  EXPECT_GE(elapsed, 0.5);
  EXPECT_LT(elapsed, 1.3);
  EXPECT_EQ(s->fired(0), 1u);
}

TEST_F(FaultInjectionTest, ModbusExceptionIsTheServersAnswerNotRetried) {
  schedule({[] {
    FaultSpec f = at_request(FaultKind::modbus_exception, 1);
    f.code = 4;
    return f;
  }()});
  const auto before = counters();
  try {
    coil_->set_field({100.0, 0.0, 0.0});
    ADD_FAILURE() << "no exception reply";
  } catch (const ModbusError& e) {
    EXPECT_FALSE(e.transient());
    EXPECT_EQ(e.exception_code(), 4);
  }
  EXPECT_EQ(counters().retries, before.retries);
  // The refused request was not carried out; the next one is.
  EXPECT_EQ(coils_.setpoint_nT(), (instruments::Vec3{0.0, 0.0, 0.0}));
  coil_->set_field({100.0, 0.0, 0.0});
  EXPECT_EQ(coils_.setpoint_nT(), (instruments::Vec3{100.0, 0.0, 0.0}));
}

TEST_F(FaultInjectionTest, RefuseConnectionsDropsClientsOnTimeAndListensAgainAfterForS) {
  const double t0 = clock_->now_s();
  schedule({at_s(FaultKind::refuse_connections, t0 + 0.2, 0.6)});
  ASSERT_EQ(server_.clients(), 1u);
  // No traffic needed: the server's loop wakes for the edge.
  ASSERT_TRUE(wait_until(
      *clock_, [&] { return server_.clients() == 0; }, 2.0));
  EXPECT_LT(clock_->now_s() - t0, 0.6);
  try {
    coil_->read_field();
    ADD_FAILURE() << "connected while refusing";
  } catch (const ModbusError& e) {
    EXPECT_TRUE(e.transient());
    EXPECT_NE(std::string(e.what()).find("connect"), std::string::npos) << e.what();
  }
  ASSERT_TRUE(wait_until(
      *clock_,
      [&] {
        try {
          coil_->read_field();
          return true;
        } catch (const ModbusError&) {
          return false;
        }
      },
      3.0));
  EXPECT_GE(clock_->now_s() - t0, 0.8);
}

TEST_F(FaultInjectionTest, LatchFaultAtARequestIsSeenByThatRequest) {
  coil_->set_field({1000.0, 0.0, 0.0});
  coil_->set_output(true);
  FaultSpec latch = at_request(FaultKind::latch_fault, 1);
  latch.bits = static_cast<std::uint16_t>(CoilFault::over_temperature);
  schedule({latch});
  const auto st = coil_->status();  // request 1
  EXPECT_TRUE(st.any_fault);
  EXPECT_FALSE(st.output_on);
  EXPECT_EQ(st.faults, latch.bits);
  try {
    coil_->set_output(true);
    ADD_FAILURE() << "output enabled with a latched fault";
  } catch (const instruments::InstrumentError& e) {
    EXPECT_FALSE(e.transient());
    EXPECT_NE(std::string(e.what()).find("over-temperature"), std::string::npos) << e.what();
  }
}

TEST_F(FaultInjectionTest, TimedDeviceFaultsActWithoutTraffic) {
  const double t0 = clock_->now_s();
  schedule({at_s(FaultKind::interlock_open, t0 + 0.1),
            at_s(FaultKind::stop_server_heartbeat, t0 + 0.1),
            at_s(FaultKind::sensor_unplug, t0 + 0.1)});
  ASSERT_TRUE(wait_until(
      *clock_, [&] { return !coils_.interlock_closed() && !coils_.dut_power(); }, 2.0));
  RawClient raw(server_.port());
  const auto heartbeat = [&] {
    std::uint16_t v = 0;
    EXPECT_EQ(modbus_read_input_registers(raw.get(), addr(Input::server_heartbeat), 1, &v), 1);
    return v;
  };
  const auto frozen = heartbeat();
  clock_->sleep_for(0.1);  // 10 control cycles
  EXPECT_EQ(heartbeat(), frozen);
  EXPECT_FALSE(coil_->status().interlock_ok);
  ModbusPowerSwitch relay(coil_->connection());
  EXPECT_FALSE(relay.power());
}

}  // namespace
}  // namespace hb::modbus
