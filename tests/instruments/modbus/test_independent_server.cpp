// The driver, unchanged, against an independent implementation of the spec: a pymodbus server
// (independent_server.py) written from docs/protocols/coil-controller-modbus.md alone, in another
// process. Raw expectations use bit patterns worked out by hand, not the driver's packing.
#include <fcntl.h>
#include <gtest/gtest.h>
#include <modbus/modbus.h>
#include <poll.h>
#include <signal.h>
#include <spawn.h>
#include <sys/wait.h>
#include <unistd.h>

#include <array>
#include <cerrno>
#include <chrono>
#include <cstdlib>
#include <memory>
#include <string>
#include <vector>

#include "../test_support.hpp"
#include "hb/instruments/clock.hpp"
#include "hb/modbus/coil_controller.hpp"
#include "sim_fixture.hpp"

extern char** environ;

namespace hb::modbus {
namespace {

using instruments::CoilFault;
using instruments::InstrumentError;
using instruments::Vec3;
using std::chrono::milliseconds;
using testing::RawClient;
using testing::wait_until;

constexpr const char* kPython = "/usr/bin/python3";  // Debian's, which has python3-pymodbus
const std::string kServerScript =
    std::string(HB_SOURCE_DIR) + "/tests/instruments/modbus/independent_server.py";

// independent_server.py in a child process on an ephemeral port; its "ready PORT" line says
// it listens. stop() sends SIGTERM and returns the exit code.
class PythonServer {
 public:
  explicit PythonServer(std::vector<std::string> extra_args) {
    int fds[2];
    if (pipe2(fds, O_CLOEXEC) != 0) throw std::runtime_error("pipe2 failed");
    posix_spawn_file_actions_t actions;
    posix_spawn_file_actions_init(&actions);
    posix_spawn_file_actions_adddup2(&actions, fds[1], STDOUT_FILENO);
    std::vector<std::string> args = {kPython, kServerScript, "0"};
    args.insert(args.end(), extra_args.begin(), extra_args.end());
    std::vector<char*> argv;
    for (auto& a : args) argv.push_back(a.data());
    argv.push_back(nullptr);
    const int spawned = posix_spawn(&pid_, kPython, &actions, nullptr, argv.data(), environ);
    posix_spawn_file_actions_destroy(&actions);
    ::close(fds[1]);
    if (spawned != 0) {
      ::close(fds[0]);
      pid_ = -1;
      throw std::runtime_error("posix_spawn " + std::string(kPython) + " failed");
    }
    ready_line_ = read_line(fds[0], std::chrono::seconds(5));
    ::close(fds[0]);
    if (ready_line_.rfind("ready ", 0) == 0) port_ = std::stoi(ready_line_.substr(6));
  }
  PythonServer(const PythonServer&) = delete;
  PythonServer& operator=(const PythonServer&) = delete;
  ~PythonServer() { stop(); }

  // The exit code after SIGTERM, -1 when it had to be killed or did not exit normally.
  int stop() {
    if (pid_ <= 0) return exit_code_;
    kill(pid_, SIGTERM);
    int status = 0;
    const auto deadline = std::chrono::steady_clock::now() + std::chrono::seconds(3);
    pid_t done = 0;
    while ((done = waitpid(pid_, &status, WNOHANG)) == 0 &&
           std::chrono::steady_clock::now() < deadline) {
      poll(nullptr, 0, 10);
    }
    if (done == 0) {
      kill(pid_, SIGKILL);
      waitpid(pid_, &status, 0);
      status = -1;
    }
    pid_ = -1;
    exit_code_ = (status != -1 && WIFEXITED(status)) ? WEXITSTATUS(status) : -1;
    return exit_code_;
  }

  std::uint16_t port() const { return port_; }
  const std::string& ready_line() const { return ready_line_; }

 private:
  // Up to the first newline, or what came before `limit` passed or the pipe closed.
  static std::string read_line(int fd, std::chrono::milliseconds limit) {
    std::string line;
    const auto deadline = std::chrono::steady_clock::now() + limit;
    while (line.find('\n') == std::string::npos) {
      const auto left = std::chrono::duration_cast<std::chrono::milliseconds>(
          deadline - std::chrono::steady_clock::now());
      if (left.count() <= 0) break;
      pollfd p{fd, POLLIN, 0};
      if (poll(&p, 1, static_cast<int>(left.count())) != 1) break;
      char buf[64];
      const auto n = ::read(fd, buf, sizeof buf);
      if (n <= 0) break;
      line.append(buf, static_cast<std::size_t>(n));
    }
    return line.substr(0, line.find('\n'));
  }

  pid_t pid_ = -1;
  int exit_code_ = -1;
  std::uint16_t port_ = 0;
  std::string ready_line_;
};

using hb::test::contains;
using hb::test::expect_error;

class IndependentServerTest : public ::testing::Test {
 protected:
  // A missing Python module makes the server print which Debian packages to install
  // instead of its ready line: start() fails with that line.
  void SetUp() override { start(); }

  void TearDown() override {
    coil_.reset();
    if (server_) {
      EXPECT_EQ(server_->stop(), 0) << "the server must exit cleanly on SIGTERM";
    }
  }

  void start(std::vector<std::string> args = {}) {
    coil_.reset();
    if (server_) server_->stop();
    server_ = std::make_unique<PythonServer>(std::move(args));
    ASSERT_NE(server_->port(), 0) << "no ready line: '" << server_->ready_line() << "'";
    coil_ =
        std::make_unique<ModbusCoilController>(TcpEndpoint{"127.0.0.1", server_->port(), 1},
                                               *clock_, ConnectionOptions{milliseconds{500}, 1});
  }

  std::vector<std::uint16_t> raw_holding(RawClient& raw, int addr, int count) {
    std::vector<std::uint16_t> regs(static_cast<std::size_t>(count));
    EXPECT_EQ(modbus_read_registers(raw.get(), addr, count, regs.data()), count)
        << modbus_strerror(errno);
    return regs;
  }

  std::unique_ptr<instruments::Clock> clock_ = instruments::make_real_clock();
  std::unique_ptr<PythonServer> server_;
  std::unique_ptr<ModbusCoilController> coil_;
};

TEST_F(IndependentServerTest, IdentifiesModelSerialAndProtocol) {
  const auto id = coil_->identify();
  EXPECT_EQ(id.model, "VMS-12");
  EXPECT_EQ(id.serial, "PYM-0001");
  EXPECT_EQ(id.firmware, "protocol 1.0");
  EXPECT_EQ(coil_->field_limit_nT(), 20000.0);
}

TEST_F(IndependentServerTest, RefusesProtocolMajorVersionTwo) {
  ASSERT_NO_FATAL_FAILURE(start({"--protocol-version", "0x0200"}));
  const auto e = expect_error([&] { coil_->identify(); });
  EXPECT_EQ(e.operation(), "identify");
  EXPECT_TRUE(contains(e.detail(), "protocol_version 2.0 is not supported")) << e.what();
  EXPECT_FALSE(e.transient());
}

TEST_F(IndependentServerTest, SetpointRoundTripsAsExactBigEndianFloats) {
  const Vec3 target{1234.5, -2500.0, 4000.0};
  coil_->set_field(target);
  EXPECT_EQ(coil_->read_field(), target);  // float32-exact values, so exact equality
  EXPECT_TRUE(coil_->status().settled);
  RawClient raw(server_->port());
  // 1234.5f = 0x449A5000, -2500f = 0xC51C4000, 4000f = 0x457A0000, high word first.
  const std::vector<std::uint16_t> abcd{0x449A, 0x5000, 0xC51C, 0x4000, 0x457A, 0x0000};
  EXPECT_EQ(raw_holding(raw, 0, 6), abcd);
}

TEST_F(IndependentServerTest, OutputEnableShowsInStatusAndDrivesCurrent) {
  EXPECT_FALSE(coil_->status().output_on);
  coil_->set_field({1000.0, 0.0, -500.0});
  coil_->set_output(true);
  const auto status = coil_->status();
  EXPECT_TRUE(status.output_on);
  EXPECT_TRUE(status.remote);
  EXPECT_TRUE(status.interlock_ok);
  EXPECT_FALSE(status.any_fault);
  EXPECT_EQ(status.faults, 0);
  // The independent server's coil constant is 25 000 nT/A on every axis.
  const Vec3 current = coil_->read_current_A();
  EXPECT_NEAR(current[0], 0.04, 1e-6);
  EXPECT_NEAR(current[2], -0.02, 1e-6);
  RawClient raw(server_->port());
  EXPECT_EQ(raw_holding(raw, 6, 1)[0] & 1u, 1u);  // HR 6 bit0
  coil_->set_output(false);
  EXPECT_FALSE(coil_->status().output_on);
  EXPECT_EQ(raw_holding(raw, 6, 1)[0] & 1u, 0u);
}

TEST_F(IndependentServerTest, SetpointBeyondTheLimitIsRefusedBeforeAnyWrite) {
  coil_->set_field({20000.0, -20000.0, 0.0});  // |setpoint| == limit is allowed
  coil_->set_field({1234.5, -2500.0, 4000.0});
  RawClient raw(server_->port());
  const auto before = raw_holding(raw, 0, 6);
  const auto e = expect_error([&] { coil_->set_field({0.0, 20000.5, 0.0}); });
  EXPECT_TRUE(contains(e.detail(), "nothing written")) << e.what();
  EXPECT_EQ(raw_holding(raw, 0, 6), before);
  EXPECT_EQ(coil_->read_field(), (Vec3{1234.5, -2500.0, 4000.0}));

  // The server enforces the same limit on its own: a raw FC16 of 30000 nT on x is exception 03.
  const std::array<std::uint16_t, 6> beyond{0x46EA, 0x6000, 0, 0, 0, 0};  // 30000f = 0x46EA6000
  errno = 0;
  EXPECT_EQ(modbus_write_registers(raw.get(), 0, 6, beyond.data()), -1);
  EXPECT_EQ(errno, EMBXILVAL) << modbus_strerror(errno);
  EXPECT_EQ(raw_holding(raw, 0, 6), before);
}

TEST_F(IndependentServerTest, PowerSwitchTogglesCoilZero) {
  ModbusPowerSwitch dut(coil_->connection());
  RawClient raw(server_->port());
  std::uint8_t bit = 0xFF;
  ASSERT_EQ(modbus_read_bits(raw.get(), 0, 1, &bit), 1) << modbus_strerror(errno);
  EXPECT_EQ(bit, 1);  // the DUT relay is on at power-up
  dut.set_power(false);
  ASSERT_EQ(modbus_read_bits(raw.get(), 0, 1, &bit), 1) << modbus_strerror(errno);
  EXPECT_EQ(bit, 0);
  EXPECT_FALSE(dut.power());
  dut.set_power(true);
  ASSERT_EQ(modbus_read_bits(raw.get(), 0, 1, &bit), 1) << modbus_strerror(errno);
  EXPECT_EQ(bit, 1);
  EXPECT_TRUE(dut.power());
}

TEST_F(IndependentServerTest, ArmedWatchdogIsFedUntilDisarmed) {
  coil_->set_output(true);
  coil_->arm_watchdog(milliseconds{200});
  RawClient raw(server_->port());
  EXPECT_EQ(raw_holding(raw, 7, 1)[0], 200);
  const std::uint16_t first = raw_holding(raw, 8, 1)[0];
  clock_->sleep_for(0.3);  // 1.5 timeouts: the feeder (every 50 ms) keeps the output on
  const std::uint16_t later = raw_holding(raw, 8, 1)[0];
  EXPECT_NE(later, first);
  EXPECT_GT(coil_->heartbeats_sent(), 0u);
  const auto status = coil_->status();
  EXPECT_TRUE(status.output_on);
  EXPECT_EQ(status.faults & static_cast<std::uint16_t>(CoilFault::watchdog), 0);
  coil_->disarm_watchdog();
  EXPECT_EQ(raw_holding(raw, 7, 1)[0], 0);
}

// The device's side of the watchdog, then the driver's fault handling: exception 04 on enable
// while the fault is latched, and reset_faults clears it.
TEST_F(IndependentServerTest, WatchdogTripLatchesUntilFaultReset) {
  coil_->set_field({1000.0, 2000.0, 3000.0});
  coil_->set_output(true);
  coil_->arm_watchdog(milliseconds{150});
  coil_.reset();  // leaves the watchdog armed and unfed
  ModbusCoilController coil(TcpEndpoint{"127.0.0.1", server_->port(), 1}, *clock_);
  constexpr auto kWatchdog = static_cast<std::uint16_t>(CoilFault::watchdog);
  ASSERT_TRUE(wait_until(
      *clock_, [&] { return (coil.status().faults & kWatchdog) != 0; }, 2.0));
  const auto tripped = coil.status();
  EXPECT_FALSE(tripped.output_on);
  EXPECT_TRUE(tripped.any_fault);
  EXPECT_EQ(coil.read_field(), (Vec3{0.0, 0.0, 0.0}));

  coil.disarm_watchdog();
  const auto e = expect_error([&] { coil.set_output(true); });
  EXPECT_TRUE(contains(e.detail(), "output enable refused")) << e.what();
  EXPECT_TRUE(contains(e.detail(), "watchdog")) << e.what();
  coil.reset_faults();
  EXPECT_FALSE(coil.status().any_fault);
  coil.set_output(true);
  EXPECT_TRUE(coil.status().output_on);
}

}  // namespace
}  // namespace hb::modbus
