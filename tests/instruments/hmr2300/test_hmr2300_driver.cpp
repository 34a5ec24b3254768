// The real driver on a real pty against the simulator, over a SimWorld on the real clock.
#include <cmath>
#include <numeric>

#include "hb/hmr2300/hmr2300.hpp"
#include "hb/hmr2300/protocol.hpp"
#include "pty_fixture.hpp"

namespace hb::hmr2300 {
namespace {

using instruments::InstrumentError;
using instruments::MagSample;
using instruments::OutputFormat;
using testing::PtySimTest;

class DriverTest : public PtySimTest {
 protected:
  DriverTest() : driver(sim.link_path(), 9600, 0, *clock) {}

  // At zero field W = B0 + δ_session + noise; the mean of n readings has σ/√n per axis with
  // σ² = sensor noise² + coil residual² + q²/12 (q = one count). 5σ/√n: false alarms ~1e-6.
  void expect_mean_matches_truth(const std::vector<MagSample>& samples) {
    const sim::SensorTruth& truth = world->sensor.truth();
    const auto delta = world->sensor.session_offset_nT();
    const double q = kNanoteslaPerCount;
    const double noise = world->coil.params().noise_nT;
    const double sigma = std::sqrt(truth.noise_nT * truth.noise_nT + noise * noise + q * q / 12);
    const double tol = 5 * sigma / std::sqrt(static_cast<double>(samples.size()));
    for (std::size_t axis = 0; axis < 3; ++axis) {
      double sum = 0;
      for (const auto& s : samples) sum += s.field_nT[axis];
      EXPECT_NEAR(sum / samples.size(), truth.B0_nT[axis] + delta[axis], tol) << "axis " << axis;
    }
  }

  Hmr2300 driver;
};

TEST_F(DriverTest, IdentifyReturnsTheSimulatorsSerialAndFirmware) {
  const auto id = driver.identify();
  EXPECT_EQ(id.model, "HMR2300");
  EXPECT_EQ(id.serial, world->sensor.truth().serial);
  EXPECT_EQ(id.firmware, world->sensor.truth().firmware);
}

TEST_F(DriverTest, AsciiTenHzReadsTenInOneSecondMatchingTruth) {
  driver.configure({10.0, OutputFormat::ascii});
  EXPECT_FALSE(world->sensor.settings().binary);
  EXPECT_EQ(world->sensor.settings().rate_sps, 10);
  driver.start_stream();
  const auto first = driver.read(3, 1.0);
  for (const auto& s : first) EXPECT_FALSE(s.valid);  // power-up set/reset pulse
  const double t0 = clock->now_s();
  const auto samples = driver.read(10, 1.0);
  const double elapsed = clock->now_s() - t0;
  EXPECT_GT(elapsed, 0.8);
  EXPECT_LT(elapsed, 1.2);
  ASSERT_EQ(samples.size(), 10u);
  for (std::size_t i = 0; i < samples.size(); ++i) {
    EXPECT_TRUE(samples[i].valid);
    EXPECT_GE(samples[i].t_s, t0);
    for (std::size_t a = 0; a < 3; ++a) {
      EXPECT_DOUBLE_EQ(samples[i].field_nT[a], samples[i].raw[a] * kNanoteslaPerCount);
    }
    if (i > 0) {
      EXPECT_NEAR(samples[i].t_s - samples[i - 1].t_s, 0.1, 0.04);
    }
  }
  expect_mean_matches_truth(samples);
  EXPECT_EQ(driver.counters().bad_frames, 0u);
  EXPECT_GE(driver.counters().frames, 13u);
}

TEST_F(DriverTest, BinaryFiftySpsMatchesTruth) {
  driver.configure({50.0, OutputFormat::binary});
  EXPECT_TRUE(world->sensor.settings().binary);
  driver.start_stream();
  driver.read(3, 1.0);
  const double t0 = clock->now_s();
  const auto samples = driver.read(50, 0.5);
  EXPECT_NEAR(clock->now_s() - t0, 1.0, 0.2);
  for (const auto& s : samples) EXPECT_TRUE(s.valid);
  expect_mean_matches_truth(samples);
  const auto c = driver.counters();
  EXPECT_EQ(c.bad_frames, 0u);
  EXPECT_EQ(c.resyncs, 0u);
  // Replies still work after a binary stream.
  driver.stop_stream();
  EXPECT_EQ(driver.identify().serial, world->sensor.truth().serial);
}

// One driver at a time on the pty: two readers of one slave would steal each other's replies.
TEST_F(PtySimTest, ConfigureRefusesWhatTheSensorOrLinkCannotDo) {
  const auto refused = [&](Hmr2300& d, double rate, OutputFormat f) {
    try {
      d.configure({rate, f});
    } catch (const InstrumentError& e) {
      EXPECT_FALSE(e.transient()) << e.what();
      return true;
    }
    return false;
  };
  {
    Hmr2300 slow(sim.link_path(), 9600, 0, *clock);
    EXPECT_TRUE(refused(slow, 40, OutputFormat::ascii));    // > 30 sps ASCII at 9600
    EXPECT_TRUE(refused(slow, 123, OutputFormat::binary));  // > 100 sps binary at 9600
    EXPECT_TRUE(refused(slow, 12.5, OutputFormat::ascii));  // not a datasheet rate
    EXPECT_TRUE(refused(slow, 155, OutputFormat::binary));
    EXPECT_EQ(world->sensor.settings().rate_sps, 20);  // nothing was sent
    EXPECT_FALSE(refused(slow, 100, OutputFormat::binary));
    EXPECT_EQ(world->sensor.settings().rate_sps, 100);
  }
  Hmr2300 fast(sim.link_path(), 19200, 0, *clock);
  EXPECT_TRUE(refused(fast, 60, OutputFormat::ascii));  // > 50 sps ASCII at 19200
  EXPECT_FALSE(refused(fast, 154, OutputFormat::binary));
  EXPECT_EQ(world->sensor.settings().rate_sps, 154);
}

TEST_F(DriverTest, ReadTimesOutWhenTheSensorIsPoweredOff) {
  driver.configure({20.0, OutputFormat::ascii});
  driver.start_stream();
  ASSERT_EQ(driver.read(2, 1.0).size(), 2u);
  world->coil.set_dut_power(false);
  clock->sleep_for(0.05);
  const double t0 = clock->now_s();
  try {
    driver.read(1, 0.3);
    FAIL() << "read returned from a powered-off sensor";
  } catch (const InstrumentError& e) {
    EXPECT_TRUE(e.transient());
    EXPECT_EQ(e.operation(), "read");
  }
  const double elapsed = clock->now_s() - t0;
  EXPECT_GE(elapsed, 0.29);
  EXPECT_LT(elapsed, 0.5);
}

TEST_F(DriverTest, AfterPowerCycleReadingsResumeFirstThreeInvalid) {
  driver.configure({20.0, OutputFormat::binary});
  driver.start_stream();
  driver.read(5, 1.0);
  const auto delta_before = world->sensor.session_offset_nT();
  world->coil.set_dut_power(false);
  clock->sleep_for(0.05);
  world->coil.set_dut_power(true);
  driver.power_cycled();
  EXPECT_THROW(driver.read(1, 0.1), InstrumentError);  // no stream after power_cycled()
  EXPECT_FALSE(world->sensor.settings().binary);       // the sensor is back at factory
  driver.configure({25.0, OutputFormat::ascii});
  driver.start_stream();
  const auto samples = driver.read(8, 1.0);
  for (std::size_t i = 0; i < samples.size(); ++i) EXPECT_EQ(samples[i].valid, i >= 3) << i;
  EXPECT_NE(world->sensor.session_offset_nT(), delta_before);  // a new session
  EXPECT_EQ(world->sensor.settings().rate_sps, 25);
}

TEST_F(DriverTest, BadFramesAreCountedNotReturned) {
  driver.configure({50.0, OutputFormat::binary});
  driver.start_stream();
  driver.read(3, 1.0);
  sim.flip_next_byte();  // X high byte ^ 0x80: out of range
  const auto samples = driver.read(20, 0.5);
  for (const auto& s : samples) {
    for (auto v : s.raw) EXPECT_LE(std::abs(v), 1000);  // near zero field, no wild value
  }
  const auto c = driver.counters();
  EXPECT_GE(c.bad_frames, 1u);
  EXPECT_GE(c.resyncs, 1u);
}

TEST_F(DriverTest, AsciiStreamSurvivesGarbageAndStillSeesReplies) {
  driver.configure({20.0, OutputFormat::ascii});
  driver.start_stream();
  driver.read(3, 1.0);
  sim.inject_garbage(std::string("\x01\x02\x03\x04\r", 5));
  const auto samples = driver.read(10, 0.5);
  EXPECT_EQ(samples.size(), 10u);
  EXPECT_EQ(driver.counters().bad_frames, 1u);
  // ASCII replies are told apart from readings while streaming.
  EXPECT_EQ(driver.identify().serial, world->sensor.truth().serial);
  EXPECT_EQ(driver.read(2, 0.5).size(), 2u);
}

TEST_F(PtySimTest, SilentSensorTimesOutWithinTheRetryBound) {
  Hmr2300 quick(sim.link_path(), 9600, 0, *clock, {0.1, 1});
  sim.set_silent(true);
  const double t0 = clock->now_s();
  try {
    quick.identify();
    FAIL() << "identify answered by a silent sensor";
  } catch (const InstrumentError& e) {
    EXPECT_TRUE(e.transient());
    EXPECT_NE(std::string(e.what()).find("*00#"), std::string::npos) << e.what();
  }
  const double elapsed = clock->now_s() - t0;
  EXPECT_GE(elapsed, 0.19);  // two attempts of 0.1 s
  EXPECT_LT(elapsed, 0.4);
  sim.set_silent(false);
  EXPECT_EQ(quick.identify().serial, world->sensor.truth().serial);
}

TEST_F(PtySimTest, OpensFromUriAndAddressesItsDeviceId) {
  {
    auto viauri = Hmr2300::from_uri("hmr2300://" + sim.link_path() + "?baud=19200&id=00", *clock);
    EXPECT_EQ(viauri->identify().serial, world->sensor.truth().serial);
  }
  {
    Hmr2300 other(sim.link_path(), 9600, 5, *clock, {0.1, 0});
    EXPECT_THROW(other.identify(), InstrumentError);  // no device 05 on this line
  }
  EXPECT_THROW(Hmr2300("/nonexistent/tty", 9600, 0, *clock), InstrumentError);
}

}  // namespace
}  // namespace hb::hmr2300
