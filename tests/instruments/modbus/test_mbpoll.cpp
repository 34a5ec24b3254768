// A third-party Modbus master (mbpoll) against the simulator's server: the map as another
// tool reads it, with PDU addressing (-0) and big-endian word order (-B) as the spec says.
#include <gtest/gtest.h>
#include <sys/wait.h>

#include <cstdio>
#include <cstdlib>
#include <string>

#include "hb/modbus/register_map.hpp"
#include "sim_fixture.hpp"

namespace hb::modbus {
namespace {

using instruments::Vec3;
using testing::wait_until;

struct MbpollRun {
  int exit_code;
  std::string output;  // stdout and stderr
};

class MbpollTest : public testing::SimServerTest {
 protected:
  void SetUp() override {
    if (std::system("command -v mbpoll >/dev/null 2>&1") != 0)
      FAIL() << "mbpoll is missing: install the Debian package mbpoll (scripts/setup.sh does)";
  }

  // `args` go between the fixed options and the host; `values` (if any) after it. mbpoll's
  // own timeout (-o 1) bounds every call.
  MbpollRun mbpoll(const std::string& args, const std::string& values = "") {
    const std::string cmd = "mbpoll -m tcp -p " + std::to_string(server_.port()) +
                            " -a 1 -0 -1 -o 1 " + args + " 127.0.0.1" +
                            (values.empty() ? "" : " -- " + values) + " 2>&1";
    MbpollRun run{-1, {}};
    FILE* pipe = popen(cmd.c_str(), "r");
    if (pipe == nullptr) return run;
    char buf[512];
    while (std::fgets(buf, sizeof buf, pipe) != nullptr) run.output += buf;
    const int status = pclose(pipe);
    run.exit_code = WIFEXITED(status) ? WEXITSTATUS(status) : -1;
    return run;
  }

  static bool has(const MbpollRun& run, const std::string& part) {
    return run.output.find(part) != std::string::npos;
  }

  // The value mbpoll printed for `ref` ("[18]: \t24"), or -1.
  static long value_at(const MbpollRun& run, int ref) {
    const std::string key = "[" + std::to_string(ref) + "]: \t";
    const auto at = run.output.find(key);
    return at == std::string::npos ? -1
                                   : std::strtol(run.output.c_str() + at + key.size(), nullptr, 0);
  }
};

TEST_F(MbpollTest, ReadsTheSetpointsAsBigEndianFloats) {
  coils_.set_setpoint_nT({1.5, -2.5, 100000.0});
  const MbpollRun run = mbpoll("-t 4:float -B -r 0 -c 3");
  ASSERT_EQ(run.exit_code, 0) << run.output;
  EXPECT_TRUE(has(run, "[0]: \t1.5\n")) << run.output;
  EXPECT_TRUE(has(run, "[2]: \t-2.5\n")) << run.output;
  EXPECT_TRUE(has(run, "[4]: \t100000\n")) << run.output;
}

TEST_F(MbpollTest, WrittenSetpointReachesTheCoilSystem) {
  const MbpollRun run = mbpoll("-t 4:float -B -r 0", "1000.5 -2000 300");
  ASSERT_EQ(run.exit_code, 0) << run.output;
  EXPECT_TRUE(has(run, "Written 3 references")) << run.output;
  EXPECT_EQ(coils_.setpoint_nT(), (Vec3{1000.5, -2000.0, 300.0}));
}

TEST_F(MbpollTest, ReadsStatusAndProtocolVersion) {
  coils_.write_control(sim::CoilSystem::kControlOutputEnable);
  const MbpollRun status = mbpoll("-t 3 -r 18 -c 2");
  ASSERT_EQ(status.exit_code, 0) << status.output;
  // output on | remote | interlock ok and no fault; "settled" depends on the noise at zero.
  EXPECT_EQ(value_at(status, 18) & ~kStatusSettled,
            kStatusOutputOn | kStatusRemote | kStatusInterlockOk)
      << status.output;
  EXPECT_EQ(value_at(status, 19), 0) << status.output;
  const MbpollRun version = mbpoll("-t 3:hex -r 23 -c 1");
  ASSERT_EQ(version.exit_code, 0) << version.output;
  EXPECT_TRUE(has(version, "[23]: \t0x0100\n")) << version.output;
}

TEST_F(MbpollTest, OutOfMapReadIsIllegalDataAddress) {
  for (const char* args : {"-t 3 -r 40 -c 1", "-t 4 -r 15 -c 1", "-t 4 -r 44 -c 1", "-t 0 -r 1"}) {
    const MbpollRun run = mbpoll(args);
    EXPECT_NE(run.exit_code, 0) << args;
    EXPECT_TRUE(has(run, "Illegal data address")) << args << ": " << run.output;
  }
}

TEST_F(MbpollTest, DutRelayCoilWrite) {
  ASSERT_TRUE(coils_.dut_power());
  const MbpollRun off = mbpoll("-t 0 -r 0", "0");
  ASSERT_EQ(off.exit_code, 0) << off.output;
  EXPECT_FALSE(coils_.dut_power());
  const MbpollRun read = mbpoll("-t 0 -r 0 -c 1");
  EXPECT_EQ(value_at(read, 0), 0) << read.output;
  const MbpollRun on = mbpoll("-t 0 -r 0", "1");
  ASSERT_EQ(on.exit_code, 0) << on.output;
  EXPECT_TRUE(coils_.dut_power());
}

TEST_F(MbpollTest, WatchdogTripsWithoutHeartbeat) {
  coils_.write_control(sim::CoilSystem::kControlOutputEnable);
  const double armed_s = clock_->now_s();
  const MbpollRun arm = mbpoll("-t 4 -r 7", "200");
  ASSERT_EQ(arm.exit_code, 0) << arm.output;
  EXPECT_EQ(coils_.watchdog_ms(), 200);
  const auto watchdog = static_cast<std::uint16_t>(instruments::CoilFault::watchdog);
  ASSERT_TRUE(wait_until(
      *clock_, [&] { return (coils_.faults() & watchdog) != 0; }, 2.0));
  EXPECT_GE(clock_->now_s() - armed_s, 0.2);
  const MbpollRun status = mbpoll("-t 3 -r 18 -c 2");
  ASSERT_EQ(status.exit_code, 0) << status.output;
  // status: remote | interlock ok | any fault, output off; faults: watchdog (bit 5 = 32).
  EXPECT_EQ(value_at(status, 18) & ~kStatusSettled,
            kStatusRemote | kStatusInterlockOk | kStatusAnyFault)
      << status.output;
  EXPECT_EQ(value_at(status, 19), 32) << status.output;
}

}  // namespace
}  // namespace hb::modbus
