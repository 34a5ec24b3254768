// The chamber driver against the simulated chamber's server over loopback, and a third-party
// master (mbpoll) reading and writing the map as docs/protocols/chamber-modbus.md shows.
#include <gtest/gtest.h>
#include <sys/wait.h>

#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <memory>
#include <string>

#include "hb/instruments/clock.hpp"
#include "hb/modbus/chamber.hpp"
#include "hb/modbus/chamber_map.hpp"
#include "hb/modbus/register_map.hpp"
#include "hb/sim/chamber_model.hpp"
#include "hb/sim/chamber_server.hpp"

namespace hb::modbus {
namespace {

using instruments::ChamberAlarm;
using instruments::InstrumentError;
using instruments::TemperatureRange;

// The HMR2300's operating range, as the instrument factory passes it.
constexpr TemperatureRange kSensorRange{-40.0, 85.0};

class ChamberTest : public ::testing::Test {
 protected:
  ChamberTest()
      : clock_(instruments::make_real_clock()), model_(params(), *clock_, 3), server_(model_) {
    server_.start();
  }
  static sim::ChamberParams params() {
    sim::ChamberParams p;
    p.min_C = -70.0;
    p.max_C = 180.0;
    return p;
  }
  std::unique_ptr<ModbusChamber> driver() {
    return std::make_unique<ModbusChamber>(TcpEndpoint{"127.0.0.1", server_.port(), 1},
                                           kSensorRange,
                                           ConnectionOptions{std::chrono::milliseconds{300}, 1});
  }

  std::unique_ptr<instruments::Clock> clock_;
  sim::ChamberModel model_;
  sim::ChamberServer server_;
};

TEST_F(ChamberTest, IdentifiesTheController) {
  const auto id = driver()->identify();
  EXPECT_EQ(id.model, "SIM-CHAMBER");
  EXPECT_EQ(id.serial, "SIM-CH-0001");
  EXPECT_EQ(id.firmware, "protocol 1.0");
}

TEST_F(ChamberTest, TheRangeIsTheControllersWithinTheSensors) {
  const auto range = driver()->setpoint_range_C();
  // -70..180 of the controller, narrowed to the sensor's -40..85.
  EXPECT_EQ(range.min_C, -40.0);
  EXPECT_EQ(range.max_C, 85.0);
}

TEST_F(ChamberTest, SetpointBeyondTheSensorsRangeIsRefusedBeforeAnythingIsWritten) {
  auto d = driver();
  d->set_setpoint_C(60.0);
  const auto before = d->connection()->counters().transactions;
  try {
    d->set_setpoint_C(100.0);  // the controller takes it, the sensor would not
    FAIL() << "no error";
  } catch (const InstrumentError& e) {
    EXPECT_FALSE(e.transient());
    EXPECT_NE(std::string(e.what()).find("outside -40..85"), std::string::npos) << e.what();
    EXPECT_NE(std::string(e.what()).find("nothing written"), std::string::npos) << e.what();
  }
  EXPECT_EQ(d->connection()->counters().transactions, before);
  EXPECT_EQ(model_.setpoint_C(), 60.0);
  EXPECT_THROW(d->set_setpoint_C(NAN), InstrumentError);
}

TEST_F(ChamberTest, SetpointRampAndRunReachTheDevice) {
  auto d = driver();
  d->set_setpoint_C(-20.5);
  d->set_ramp_rate_C_per_min(2.5);
  d->set_running(true);
  EXPECT_EQ(model_.setpoint_C(), -20.5);
  EXPECT_EQ(d->setpoint_C(), -20.5);
  EXPECT_FLOAT_EQ(static_cast<float>(model_.ramp_rate_C_per_min()), 2.5f);
  const auto s = d->status();
  EXPECT_TRUE(s.running);
  EXPECT_TRUE(s.ramping);  // 43.5 °C at 2.5 °C/min takes minutes
  EXPECT_FALSE(s.any_alarm);
  const auto r = d->read_temperature();
  EXPECT_NEAR(r.air_C, 23.0, 0.5);
  EXPECT_NEAR(r.dut_C, 23.0, 0.5);
  EXPECT_LE(r.working_setpoint_C, 23.0);
  d->set_running(false);
  EXPECT_FALSE(d->status().running);
  EXPECT_THROW(d->set_ramp_rate_C_per_min(-1.0), InstrumentError);
}

TEST_F(ChamberTest, RunWithALatchedAlarmIsRefusedAndNamesTheAlarm) {
  auto d = driver();
  model_.latch_alarm(static_cast<std::uint16_t>(ChamberAlarm::door_open));
  try {
    d->set_running(true);
    FAIL() << "no error";
  } catch (const InstrumentError& e) {
    EXPECT_FALSE(e.transient());
    EXPECT_NE(std::string(e.what()).find("run refused"), std::string::npos) << e.what();
    EXPECT_NE(std::string(e.what()).find("door open"), std::string::npos) << e.what();
    EXPECT_NE(std::string(e.what()).find("exception 4"), std::string::npos) << e.what();
  }
  EXPECT_TRUE(d->status().any_alarm);
  d->reset_alarms();
  EXPECT_EQ(d->status().alarms, 0);
  d->set_running(true);
  EXPECT_TRUE(model_.status().running);
}

TEST_F(ChamberTest, ADroppedLinkIsReconnectedAndCounted) {
  auto d = driver();
  d->read_temperature();
  server_.drop_connections();
  d->read_temperature();  // the first attempt fails on the dead socket, the retry succeeds
  const auto c = d->connection()->counters();
  EXPECT_EQ(c.connects, 2u);
  EXPECT_EQ(c.retries, 1u);
}

TEST_F(ChamberTest, AnUnreachableChamberIsATransientErrorNamingTheRequest) {
  const std::uint16_t port = server_.port();
  server_.stop();
  ModbusChamber d(TcpEndpoint{"127.0.0.1", port, 1}, kSensorRange,
                  ConnectionOptions{std::chrono::milliseconds{200}, 1});
  try {
    d.read_temperature();
    FAIL() << "no error";
  } catch (const ModbusError& e) {
    EXPECT_TRUE(e.transient());
    EXPECT_NE(std::string(e.what()).find("chamber modbus-tcp://127.0.0.1"), std::string::npos)
        << e.what();
    EXPECT_NE(std::string(e.what()).find("FC04 read IR 0-5"), std::string::npos) << e.what();
  }
}

TEST_F(ChamberTest, AWriteToTheReadOnlyRangeIsAnIllegalAddress) {
  auto conn = driver()->connection();
  try {
    conn->write_register("poke", addr(chamber::Holding::setpoint_high_C), 0);
    FAIL() << "no error";
  } catch (const ModbusError& e) {
    EXPECT_EQ(e.exception_code(), kExceptionIllegalAddress);
    EXPECT_FALSE(e.transient());
  }
  // An exception is the device's answer: sent once, never retried.
  EXPECT_EQ(conn->counters().retries, 0u);
}

// mbpoll with the options of docs/protocols/chamber-modbus.md "Trying it with mbpoll".
struct ChamberMbpollRun {
  int exit_code;
  std::string output;
};

class ChamberMbpollTest : public ChamberTest {
 protected:
  void SetUp() override {
    if (std::system("command -v mbpoll >/dev/null 2>&1") != 0)
      FAIL() << "mbpoll is missing: install the Debian package mbpoll (scripts/setup.sh does)";
  }
  ChamberMbpollRun mbpoll(const std::string& args, const std::string& values = "") {
    const std::string cmd = "mbpoll -m tcp -p " + std::to_string(server_.port()) +
                            " -a 1 -0 -1 -o 1 " + args + " 127.0.0.1" +
                            (values.empty() ? "" : " -- " + values) + " 2>&1";
    ChamberMbpollRun run{-1, {}};
    FILE* pipe = popen(cmd.c_str(), "r");
    if (pipe == nullptr) return run;
    char buf[512];
    while (std::fgets(buf, sizeof buf, pipe) != nullptr) run.output += buf;
    const int status = pclose(pipe);
    run.exit_code = WIFEXITED(status) ? WEXITSTATUS(status) : -1;
    return run;
  }
  static double value_at(const ChamberMbpollRun& run, int ref) {
    const std::string key = "[" + std::to_string(ref) + "]: \t";
    const auto at = run.output.find(key);
    return at == std::string::npos ? NAN
                                   : std::strtod(run.output.c_str() + at + key.size(), nullptr);
  }
};

TEST_F(ChamberMbpollTest, ReadsTheProcessValueAsABigEndianFloat) {
  const ChamberMbpollRun run = mbpoll("-t 3:float -B -r 0 -c 3");
  ASSERT_EQ(run.exit_code, 0) << run.output;
  // The room's 23 °C in the air, the working setpoint and on the DUT probe.
  EXPECT_NEAR(value_at(run, 0), 23.0, 0.1) << run.output;
  EXPECT_EQ(value_at(run, 2), 23.0) << run.output;
  EXPECT_NEAR(value_at(run, 4), 23.0, 0.1) << run.output;
}

TEST_F(ChamberMbpollTest, WritesTheSetpointAndStartsTheRun) {
  ChamberMbpollRun run = mbpoll("-t 4:float -B -r 0", "-20");
  ASSERT_EQ(run.exit_code, 0) << run.output;
  EXPECT_EQ(model_.setpoint_C(), -20.0);
  run = mbpoll("-t 4 -r 4", "1");
  ASSERT_EQ(run.exit_code, 0) << run.output;
  EXPECT_TRUE(model_.status().running);
  run = mbpoll("-t 4:float -B -r 0", "200");  // beyond the controller's 180 °C
  EXPECT_EQ(run.exit_code, 1) << run.output;
  EXPECT_NE(run.output.find("Illegal data value"), std::string::npos) << run.output;
  EXPECT_EQ(model_.setpoint_C(), -20.0);
}

}  // namespace
}  // namespace hb::modbus
