// Command formatting, conversion, rate and link limits, lenient replies, the URI.
#include <gtest/gtest.h>

#include "hb/hmr2300/protocol.hpp"

namespace hb::hmr2300 {
namespace {

using instruments::InstrumentError;
using instruments::OutputFormat;

TEST(Hmr2300Protocol, CommandsCarryTwoDigitIdAndCr) {
  EXPECT_EQ(command(0, "WE"), "*00WE\r");
  EXPECT_EQ(command(7, "R=20"), "*07R=20\r");
  EXPECT_EQ(command(42, "C"), "*42C\r");
  EXPECT_EQ(command(kBroadcastId, "ID="), "*99ID=\r");
  EXPECT_EQ(escape_command(), "\x1b");
}

TEST(Hmr2300Protocol, FifteenThousandCountsPerGauss) {
  const auto nT = counts_to_nT({15000, -15000, 1});
  EXPECT_DOUBLE_EQ(nT[0], 100000.0);
  EXPECT_DOUBLE_EQ(nT[1], -100000.0);
  EXPECT_NEAR(nT[2], 6.667, 1e-3);  // datasheet: 1 count = 6.667 nT
}

TEST(Hmr2300Protocol, RatesAndLinkLimits) {
  for (int r : {10, 20, 25, 30, 40, 50, 60, 100, 123, 154}) EXPECT_TRUE(is_supported_rate(r));
  for (int r : {0, 1, 15, 155, 200}) EXPECT_FALSE(is_supported_rate(r));
  EXPECT_EQ(max_rate_sps(OutputFormat::ascii, 9600), 30);
  EXPECT_EQ(max_rate_sps(OutputFormat::ascii, 19200), 50);
  EXPECT_EQ(max_rate_sps(OutputFormat::binary, 9600), 100);
  EXPECT_EQ(max_rate_sps(OutputFormat::binary, 19200), 154);
  EXPECT_EQ(max_rate_sps(OutputFormat::binary, 4800), 0);
}

TEST(Hmr2300Protocol, SerialAndFirmwareRepliesAreReadLeniently) {
  EXPECT_EQ(serial_from_reply("SER# SIM-0001"), "SIM-0001");
  EXPECT_EQ(serial_from_reply("SER#_1234"), "1234");
  EXPECT_EQ(serial_from_reply("SER#1234  "), "1234");
  EXPECT_EQ(serial_from_reply("Serial: 42"), "42");
  EXPECT_EQ(serial_from_reply("SER 77"), "77");
  EXPECT_EQ(serial_from_reply(" 12345 "), "12345");
  EXPECT_EQ(firmware_from_reply("S/W vers: SIM-1.0"), "SIM-1.0");
  EXPECT_EQ(firmware_from_reply("S/W_vers:_2.1"), "2.1");
  EXPECT_EQ(firmware_from_reply("S/W vers 3.0"), "3.0");
  EXPECT_EQ(firmware_from_reply("4.2"), "4.2");
}

TEST(Hmr2300Protocol, UriWithAndWithoutParameters) {
  const Hmr2300Uri a = parse_uri("hmr2300:///dev/ttyUSB0?baud=19200&id=07");
  EXPECT_EQ(a.path, "/dev/ttyUSB0");
  EXPECT_EQ(a.baud, 19200);
  EXPECT_EQ(a.device_id, 7);
  const Hmr2300Uri b = parse_uri("hmr2300:///tmp/hmr.pty");
  EXPECT_EQ(b.path, "/tmp/hmr.pty");
  EXPECT_EQ(b.baud, 9600);
  EXPECT_EQ(b.device_id, 0);
}

void expect_uri_error(const std::string& uri, const std::string& mentions) {
  try {
    parse_uri(uri);
    ADD_FAILURE() << uri << " was accepted";
  } catch (const common::UriError& e) {
    EXPECT_NE(std::string(e.what()).find(mentions), std::string::npos) << e.what();
    EXPECT_NE(std::string(e.what()).find(uri), std::string::npos) << "names the URI";
  }
}

TEST(Hmr2300Protocol, UriErrorsNameTheProblem) {
  expect_uri_error("serial:///dev/ttyS0", "expected hmr2300://");
  expect_uri_error("hmr2300://dev/ttyS0", "absolute");
  expect_uri_error("hmr2300://", "absolute");
  expect_uri_error("hmr2300:///dev/ttyS0?baud=115200", "baud must be 9600 or 19200");
  expect_uri_error("hmr2300:///dev/ttyS0?baud=", "baud must be");
  expect_uri_error("hmr2300:///dev/ttyS0?id=99", "id must be a device id 00-98");
  expect_uri_error("hmr2300:///dev/ttyS0?id=-1", "id must be");
  expect_uri_error("hmr2300:///dev/ttyS0?rate=10", "unknown key 'rate' (known: baud, id)");
}

// The driver, the simulator and the recipe check take the sensor's link facts and their
// wording from the sensor catalog.
TEST(Hmr2300Protocol, TheCatalogOwnsTheBaudsAndTheRates) {
  const auto& facts = instruments::kHmr2300;
  EXPECT_EQ(facts.factory_baud, 9600);
  EXPECT_TRUE(facts.offers_baud(9600));
  EXPECT_TRUE(facts.offers_baud(19200));
  EXPECT_FALSE(facts.offers_baud(115200));
  EXPECT_EQ(facts.bauds_text(), "9600 or 19200");
  EXPECT_EQ(facts.rates_text(), "10, 20, 25, 30, 40, 50, 60, 100, 123, 154");
  EXPECT_EQ(Hmr2300Uri{}.baud, 9600);
  EXPECT_EQ(parse_uri("hmr2300:///dev/ttyS0").baud, 9600);
  EXPECT_EQ(parse_uri("hmr2300:///dev/ttyS0?baud=19200").baud, 19200);
}

}  // namespace
}  // namespace hb::hmr2300
