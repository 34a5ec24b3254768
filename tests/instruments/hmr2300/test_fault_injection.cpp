// Scheduled sensor faults in the pty simulator, seen by the real HMR2300 driver: bad frames
// are counted while the stream goes on; silence is a read timeout; a stuck sensor repeats
// itself; an unplug opens the controller's DUT relay.
#include <cmath>
#include <memory>

#include "../test_support.hpp"
#include "hb/hmr2300/hmr2300.hpp"
#include "pty_fixture.hpp"

namespace hb::hmr2300 {
namespace {

using instruments::InstrumentError;
using instruments::MagSample;
using instruments::OutputFormat;
using sim::FaultKind;
using sim::FaultSchedule;
using sim::FaultSpec;

using hb::test::wait_until;

class FaultInjectionTest : public testing::PtySimTest {
 protected:
  FaultInjectionTest() : driver(sim.link_path(), 9600, 0, *clock) {}

  // Starts a stream past its 3 power-up readings, then schedules `f` `after_s` from now.
  std::shared_ptr<FaultSchedule> stream_then(OutputFormat format, double rate_hz, FaultSpec f,
                                             double after_s = 0.0) {
    driver.configure({rate_hz, format});
    driver.start_stream();
    driver.read(3, 1.0);
    // Before the fault can fire: the driver's thread parses the port continuously, so a bad
    // frame may be counted before the test's next line runs.
    before_fault = driver.counters();
    f.at_s = clock->now_s() + after_s;
    auto s = std::make_shared<FaultSchedule>(std::vector<FaultSpec>{f});
    sim.set_fault_schedule(s, [this](bool on) { world->coil.set_dut_power(on); });
    return s;
  }

  static void expect_sane(const std::vector<MagSample>& samples) {
    for (const auto& s : samples) {
      for (auto v : s.raw) EXPECT_LE(std::abs(v), 1000);  // near zero field, no wild value
    }
  }

  Hmr2300 driver;
  instruments::MagnetometerCounters before_fault{};  // the counters as stream_then found them
};

FaultSpec fault(FaultKind kind, std::uint64_t count = 1) {
  FaultSpec f;
  f.kind = kind;
  f.count = count;
  return f;
}

TEST_F(FaultInjectionTest, GarbageIsOneBadFrameAndTheStreamGoesOn) {
  FaultSpec f = fault(FaultKind::sensor_garbage);
  f.bytes = std::string("\x01\x02\x03\r", 4);
  const auto s = stream_then(OutputFormat::ascii, 20.0, f);
  const auto before = before_fault;
  auto samples = driver.read(10, 0.5);
  EXPECT_EQ(samples.size(), 10u);
  // On a loaded machine the simulator's garbage can come after frames it had already queued:
  // a few more readings find it, and each is a good one.
  for (int more = 0; more < 10 && driver.counters().bad_frames == before.bad_frames; ++more) {
    const auto next = driver.read(1, 0.5);
    samples.insert(samples.end(), next.begin(), next.end());
  }
  expect_sane(samples);
  EXPECT_EQ(driver.counters().bad_frames - before.bad_frames, 1u);
  EXPECT_EQ(s->fired(0), 1u);
}

TEST_F(FaultInjectionTest, TruncatedAsciiFramesAreEachABadFrame) {
  stream_then(OutputFormat::ascii, 20.0, fault(FaultKind::sensor_truncated, 3));
  const auto before = before_fault;
  const auto samples = driver.read(10, 0.5);
  EXPECT_EQ(samples.size(), 10u);
  expect_sane(samples);
  const auto after = driver.counters();
  EXPECT_EQ(after.bad_frames - before.bad_frames, 3u);
  EXPECT_GE(after.frames - before.frames, 10u);
}

TEST_F(FaultInjectionTest, TruncatedBinaryFramesLoseSyncOnceAndResynchronise) {
  stream_then(OutputFormat::binary, 50.0, fault(FaultKind::sensor_truncated, 2));
  const auto before = before_fault;
  const auto samples = driver.read(20, 0.5);
  EXPECT_EQ(samples.size(), 20u);
  expect_sane(samples);
  const auto after = driver.counters();
  EXPECT_GE(after.bad_frames - before.bad_frames, 1u);
  EXPECT_GE(after.resyncs - before.resyncs, 1u);
}

TEST_F(FaultInjectionTest, FlippedAsciiFramesAreEachABadFrame) {
  stream_then(OutputFormat::ascii, 20.0, fault(FaultKind::sensor_flip_bytes, 3));
  const auto before = before_fault;
  const auto samples = driver.read(10, 0.5);
  EXPECT_EQ(samples.size(), 10u);
  expect_sane(samples);
  EXPECT_EQ(driver.counters().bad_frames - before.bad_frames, 3u);
}

TEST_F(FaultInjectionTest, FlippedBinaryFramesAreCaughtAtTheirTerminator) {
  stream_then(OutputFormat::binary, 50.0, fault(FaultKind::sensor_flip_bytes, 2));
  const auto before = before_fault;
  const auto samples = driver.read(20, 0.5);
  EXPECT_EQ(samples.size(), 20u);
  expect_sane(samples);
  EXPECT_GE(driver.counters().bad_frames - before.bad_frames, 1u);
}

TEST_F(FaultInjectionTest, SilentSensorIsAReadTimeoutUntilForSEnds) {
  FaultSpec f = fault(FaultKind::sensor_silent);
  f.for_s = 0.6;
  stream_then(OutputFormat::ascii, 20.0, f);
  ASSERT_TRUE(wait_until(
      *clock, [&] { return world->sensor.silent(); }, 1.0));
  const double t0 = clock->now_s();
  try {
    driver.read(1, 0.2);
    ADD_FAILURE() << "a silent sensor sent a reading";
  } catch (const InstrumentError& e) {
    EXPECT_TRUE(e.transient());
  }
  EXPECT_GE(clock->now_s() - t0, 0.19);
  // The stream resumes once the silence is over; the driver never stopped it.
  const auto samples = driver.read(5, 1.0);
  EXPECT_EQ(samples.size(), 5u);
  EXPECT_FALSE(world->sensor.silent());
}

TEST_F(FaultInjectionTest, SilentSensorIgnoresCommands) {
  driver.configure({20.0, OutputFormat::ascii});
  auto s = std::make_shared<FaultSchedule>(std::vector<FaultSpec>{[&] {
    FaultSpec f = fault(FaultKind::sensor_silent);
    f.at_s = clock->now_s();
    return f;
  }()});
  sim.set_fault_schedule(s);
  ASSERT_TRUE(wait_until(
      *clock, [&] { return world->sensor.silent(); }, 1.0));
  Hmr2300 quick(sim.link_path(), 9600, 0, *clock, {0.1, 0});
  EXPECT_THROW(quick.identify(), InstrumentError);
}

TEST_F(FaultInjectionTest, StuckSensorRepeatsItsLastReadingExactly) {
  stream_then(OutputFormat::ascii, 20.0, fault(FaultKind::sensor_stuck));
  ASSERT_TRUE(wait_until(
      *clock, [&] { return world->sensor.stuck(); }, 1.0));
  driver.read(2, 0.5);
  const auto samples = driver.read(10, 0.5);
  ASSERT_EQ(samples.size(), 10u);
  for (const auto& s : samples) {
    EXPECT_EQ(s.raw, samples.front().raw);
    EXPECT_TRUE(s.valid);
  }
  EXPECT_EQ(driver.counters().bad_frames, 0u);
}

TEST_F(FaultInjectionTest, UnplugOpensTheDutRelayAndSilencesTheSensor) {
  stream_then(OutputFormat::ascii, 20.0, fault(FaultKind::sensor_unplug), 0.1);
  ASSERT_TRUE(wait_until(
      *clock, [&] { return !world->coil.dut_power(); }, 1.0));
  EXPECT_FALSE(world->sensor.powered());
  // Readings queued before the unplug are still handed out; then nothing comes.
  EXPECT_THROW(driver.read(100, 0.2), InstrumentError);
  // Power back through the relay: the sensor restarts polled, as after any power cycle.
  world->coil.set_dut_power(true);
  driver.power_cycled();
  driver.configure({20.0, OutputFormat::ascii});
  driver.start_stream();
  EXPECT_EQ(driver.read(5, 1.0).size(), 5u);
}

}  // namespace
}  // namespace hb::hmr2300
