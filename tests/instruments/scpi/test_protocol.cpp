// The SCPI text layer: replies, error queue entries, program messages and header matching.
#include "hb/scpi/protocol.hpp"

#include <gtest/gtest.h>

#include "hb/scpi/endpoint.hpp"

namespace hb::scpi {
namespace {

TEST(ScpiProtocol, ErrorEntries) {
  const auto none = parse_error_entry("0,\"No error\"");
  ASSERT_TRUE(none);
  EXPECT_FALSE(none->is_error());
  EXPECT_EQ(none->message, "No error");
  const auto e = parse_error_entry(" -222,\"Data out of range\"\r");
  ASSERT_TRUE(e);
  EXPECT_EQ(e->code, -222);
  EXPECT_TRUE(e->is_error());
  EXPECT_EQ(e->message, "Data out of range");
  EXPECT_EQ(parse_error_entry("+100,unquoted")->code, 100);
  EXPECT_EQ(format_error_entry(*e), "-222,\"Data out of range\"");
  EXPECT_FALSE(parse_error_entry("1.25"));
  EXPECT_FALSE(parse_error_entry("x,\"y\""));
  EXPECT_FALSE(parse_error_entry(",\"y\""));
}

TEST(ScpiProtocol, Identity) {
  const auto idn = parse_idn("Maker Inc,PSU-1,SN42,2.1.0");
  ASSERT_TRUE(idn);
  EXPECT_EQ(idn->maker, "Maker Inc");
  EXPECT_EQ(idn->model, "PSU-1");
  EXPECT_EQ(idn->serial, "SN42");
  EXPECT_EQ(idn->firmware, "2.1.0");
  EXPECT_EQ(format_idn(*idn), "Maker Inc,PSU-1,SN42,2.1.0");
  EXPECT_FALSE(parse_idn("Maker,PSU-1,SN42"));
  EXPECT_FALSE(parse_idn("0,\"No error\""));
}

TEST(ScpiProtocol, Numbers) {
  EXPECT_DOUBLE_EQ(*parse_number("+1.500E-03"), 1.5e-3);
  EXPECT_DOUBLE_EQ(*parse_number(" -0.25 "), -0.25);
  EXPECT_DOUBLE_EQ(*parse_number("7"), 7.0);
  EXPECT_FALSE(parse_number(""));
  EXPECT_FALSE(parse_number("1.5 A"));
  EXPECT_FALSE(parse_number("nan"));
  EXPECT_FALSE(parse_number("9.9E+999"));
  // A value written and read back is the same double.
  const double v = 0.1 + 0.2;
  EXPECT_EQ(*parse_number(format_number(v)), v);
  const auto list = parse_numbers("1e-5,-2E-6, 3");
  ASSERT_TRUE(list);
  ASSERT_EQ(list->size(), 3u);
  EXPECT_DOUBLE_EQ((*list)[1], -2e-6);
  EXPECT_FALSE(parse_numbers("1,,3"));
  EXPECT_EQ(parse_bool("on"), true);
  EXPECT_EQ(parse_bool("0"), false);
  EXPECT_FALSE(parse_bool("2"));
}

TEST(ScpiProtocol, ProgramMessages) {
  const auto cs = parse_program_message("SOUR:CURR 1.5;:MEAS:CURR?; *IDN?;VOLT 5, 6");
  ASSERT_EQ(cs.size(), 4u);
  EXPECT_EQ(cs[0].header, "SOUR:CURR");
  EXPECT_FALSE(cs[0].query);
  ASSERT_EQ(cs[0].args.size(), 1u);
  EXPECT_EQ(cs[0].args[0], "1.5");
  EXPECT_EQ(cs[1].header, "MEAS:CURR");
  EXPECT_TRUE(cs[1].query);
  EXPECT_TRUE(cs[1].args.empty());
  EXPECT_EQ(cs[2].header, "*IDN");
  EXPECT_TRUE(cs[2].query);
  EXPECT_EQ(cs[3].args, (std::vector<std::string>{"5", "6"}));
  EXPECT_TRUE(parse_program_message("  ").empty());
}

TEST(ScpiProtocol, HeadersMatchShortAndLongFormsAndOptionalNodes) {
  const char* curr = "[SOURce:]CURRent[:LEVel]";
  for (const char* h :
       {"CURR", "curr", "CURRENT", "SOUR:CURR", "source:current", ":SOUR:CURR:LEV", "CURR:LEVEL"})
    EXPECT_TRUE(header_matches(h, curr)) << h;
  for (const char* h : {"CUR", "CURRE", "SOU:CURR", "LEV", "CURR:LEV:LEV", "VOLT", ""})
    EXPECT_FALSE(header_matches(h, curr)) << h;
  EXPECT_TRUE(header_matches("MEAS:CURR", "MEASure[:SCALar]:CURRent[:DC]"));
  EXPECT_TRUE(header_matches("MEAS:SCAL:CURR:DC", "MEASure[:SCALar]:CURRent[:DC]"));
  EXPECT_FALSE(header_matches("MEAS", "MEASure[:SCALar]:CURRent[:DC]"));
  EXPECT_TRUE(header_matches("syst:err", "SYSTem:ERRor[:NEXT]"));
  EXPECT_TRUE(header_matches("*idn", "*IDN"));
  EXPECT_FALSE(header_matches("*IDN", "*RST"));
}

TEST(ScpiEndpoint, Uris) {
  const auto tcp = std::get<TcpEndpoint>(parse_endpoint_uri("scpi://10.0.0.5"));
  EXPECT_EQ(tcp.host, "10.0.0.5");
  EXPECT_EQ(tcp.port, 5025);
  EXPECT_EQ(to_uri(parse_endpoint_uri("scpi://h:5026")), "scpi://h:5026");
  const auto serial =
      std::get<SerialEndpoint>(parse_endpoint_uri("scpi-serial:///dev/ttyUSB0?baud=115200"));
  EXPECT_EQ(serial.device, "/dev/ttyUSB0");
  EXPECT_EQ(serial.baud, 115200);
  EXPECT_THROW(parse_endpoint_uri("scpi://h?x=1"), UriError);
  EXPECT_THROW(parse_endpoint_uri("modbus-tcp://h"), UriError);

  const auto s = parse_supplies_uri("scpi-supplies://a:1,b:2,[::1]:3");
  EXPECT_EQ(s[0].host, "a");
  EXPECT_EQ(s[1].port, 2);
  EXPECT_EQ(s[2].host, "::1");
  EXPECT_EQ(to_supplies_uri(s), "scpi-supplies://a:1,b:2,[::1]:3");
  for (const char* bad :
       {"scpi-supplies://a:1,b:2", "scpi-supplies://a:1,b:2,c:3,d:4", "scpi-supplies://a:1,b,c:3",
        "scpi://a:1,b:2,c:3", "scpi-supplies://a:1,b:2,c:0"})
    EXPECT_THROW(parse_supplies_uri(bad), UriError) << bad;
}

}  // namespace
}  // namespace hb::scpi
