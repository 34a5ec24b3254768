// The simulator's command set, spoken to raw over its pty.
#include <sys/stat.h>

#include "hb/hmr2300/frame_parser.hpp"
#include "pty_fixture.hpp"

namespace hb::hmr2300 {
namespace {

using testing::PtySimTest;
using testing::RawPort;

TEST_F(PtySimTest, CommandsAreCaseInsensitive) {
  RawPort port(sim.link_path());
  ASSERT_TRUE(port.ok());
  EXPECT_EQ(port.exchange("*00we\r"), "OK");
  EXPECT_EQ(port.exchange("*00b\r"), "BINARY_ON");
  EXPECT_TRUE(world->sensor.settings().binary);
  EXPECT_EQ(port.exchange("*00#\r"), "SER# SIM-0001");
  EXPECT_EQ(port.exchange("*00f\r"), "S/W vers: SIM-1.0");
  EXPECT_EQ(port.exchange("*99id=\r"), "ID= 00");
}

TEST_F(PtySimTest, UnknownOrOverlongCommandsAreReEnter) {
  RawPort port(sim.link_path());
  EXPECT_EQ(port.exchange("*00XYZ\r"), "Re-Enter");
  EXPECT_EQ(port.exchange("hello\r"), "Re-Enter");
  EXPECT_EQ(port.exchange("*00" + std::string(40, 'A') + "\r"), "Re-Enter");
  EXPECT_EQ(port.exchange("*00WE\r"), "OK");
  EXPECT_EQ(port.exchange("*00R=55\r"), "Re-Enter");  // not a datasheet rate
  EXPECT_EQ(world->sensor.settings().rate_sps, 20);
}

TEST_F(PtySimTest, ConfigurationWithoutWriteEnableIsWeOff) {
  RawPort port(sim.link_path());
  EXPECT_EQ(port.exchange("*00R=50\r"), "WE_OFF");
  EXPECT_EQ(world->sensor.settings().rate_sps, 20);
  EXPECT_EQ(port.exchange("*00WE\r"), "OK");
  EXPECT_EQ(port.exchange("*00R=50\r"), "OK");
  EXPECT_EQ(world->sensor.settings().rate_sps, 50);
  // Write enable covers one command only.
  EXPECT_EQ(port.exchange("*00ZN\r"), "WE_OFF");
  EXPECT_FALSE(world->sensor.settings().zero_on);
  EXPECT_EQ(port.exchange("*00TF\r"), "WE_OFF");
  // Queries need none.
  EXPECT_EQ(port.exchange("*00Q\r"), "ID= 00 BAUD= 9600 ASCII R= 50 S/R_ON ZERO_OFF AVG_OFF");
}

TEST_F(PtySimTest, BaudChangeRepliesTwoLines) {
  RawPort port(sim.link_path());
  EXPECT_EQ(port.exchange("*99WE\r"), "OK");
  EXPECT_EQ(port.exchange("*99!BR=F\r"), "OK");
  EXPECT_EQ(port.read_line(), "BAUD= 19,200\r");
  EXPECT_EQ(world->sensor.settings().baud, 19200);
}

TEST_F(PtySimTest, PollSendsOneAsciiFrameAndOtherIdsAreIgnored) {
  RawPort port(sim.link_path());
  port.send("*00P\r");
  const std::string frame = port.read_line();
  ASSERT_EQ(frame.size(), kAsciiFrameBytes) << frame;
  FrameParser parser;
  std::vector<ParserEvent> ev;
  parser.feed(frame, ev);
  ASSERT_EQ(ev.size(), 1u);
  EXPECT_EQ(ev[0].kind, ParserEvent::Kind::reading);
  port.send("*05P\r");  // another device on the bus
  EXPECT_EQ(port.read_line(0.2), "");
}

TEST_F(PtySimTest, PoweredOffSensorIsSilent) {
  RawPort port(sim.link_path());
  EXPECT_EQ(port.exchange("*00WE\r"), "OK");
  world->coil.set_dut_power(false);
  clock->sleep_for(0.05);  // the simulator looks at power every 10 ms
  port.send("*00WE\r");
  EXPECT_EQ(port.read_line(0.2), "");
}

TEST_F(PtySimTest, StopRemovesTheLink) {
  struct stat st {};
  ASSERT_EQ(::lstat(sim.link_path().c_str(), &st), 0);
  EXPECT_TRUE(S_ISLNK(st.st_mode));
  sim.stop();
  EXPECT_NE(::lstat(sim.link_path().c_str(), &st), 0);
}

}  // namespace
}  // namespace hb::hmr2300
