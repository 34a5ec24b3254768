#include "hb/modbus/endpoint.hpp"

#include <gtest/gtest.h>

namespace hb::modbus {
namespace {

TEST(EndpointUri, TcpDefaultsAndExplicitValues) {
  const auto plain = std::get<TcpEndpoint>(parse_endpoint_uri("modbus-tcp://10.0.0.7"));
  EXPECT_EQ(plain.host, "10.0.0.7");
  EXPECT_EQ(plain.port, 502);
  EXPECT_EQ(plain.unit, 1);

  const auto full =
      std::get<TcpEndpoint>(parse_endpoint_uri("modbus-tcp://coils.lab:1502?unit=17"));
  EXPECT_EQ(full.host, "coils.lab");
  EXPECT_EQ(full.port, 1502);
  EXPECT_EQ(full.unit, 17);

  const auto v6 = std::get<TcpEndpoint>(parse_endpoint_uri("modbus-tcp://[::1]:1502"));
  EXPECT_EQ(v6.host, "::1");
  EXPECT_EQ(v6.port, 1502);
  EXPECT_EQ(to_uri(v6), "modbus-tcp://[::1]:1502?unit=1");
}

TEST(EndpointUri, RtuDefaultsAndQuery) {
  const auto plain = std::get<RtuEndpoint>(parse_endpoint_uri("modbus-rtu:///dev/ttyUSB0"));
  EXPECT_EQ(plain.device, "/dev/ttyUSB0");
  EXPECT_EQ(plain.baud, 19200);
  EXPECT_EQ(plain.parity, 'N');
  EXPECT_EQ(plain.data_bits, 8);
  EXPECT_EQ(plain.stop_bits, 1);
  EXPECT_EQ(plain.unit, 1);

  const auto full =
      std::get<RtuEndpoint>(parse_endpoint_uri("modbus-rtu:///dev/ttyS1?baud=115200&unit=247"));
  EXPECT_EQ(full.baud, 115200);
  EXPECT_EQ(full.unit, 247);
  EXPECT_EQ(to_uri(full), "modbus-rtu:///dev/ttyS1?baud=115200&unit=247");
  EXPECT_EQ(unit_of(full), 247);
}

TEST(EndpointUri, CanonicalUriParsesBackToTheSameEndpoint) {
  for (const char* uri :
       {"modbus-tcp://127.0.0.1:1502?unit=3", "modbus-rtu:///dev/pts/4?baud=9600&unit=2"}) {
    EXPECT_EQ(to_uri(parse_endpoint_uri(uri)), uri);
  }
}

TEST(EndpointUri, MalformedUrisAreRefusedWithTheReason) {
  const std::pair<const char*, const char*> cases[] = {
      {"http://127.0.0.1", "unknown scheme"},
      {"modbus-udp://127.0.0.1", "unknown scheme"},
      {"modbus-tcp://", "missing host"},
      {"modbus-tcp://:502", "missing host"},
      {"modbus-tcp://h:0", "port 0 outside 1..65535"},
      {"modbus-tcp://h:65536", "port 65536 outside"},
      {"modbus-tcp://h:12ab", "port '12ab' is not a number"},
      {"modbus-tcp://h:", "empty port"},
      {"modbus-tcp://h?unit=0", "unit 0 outside 1..247"},
      {"modbus-tcp://h?unit=248", "unit 248 outside 1..247"},
      {"modbus-tcp://h?unit=", "unit '' is not a number"},
      {"modbus-tcp://h?unit=1&unit=2", "repeated key 'unit'"},
      {"modbus-tcp://h?baud=9600", "unknown key 'baud'"},
      {"modbus-tcp://h?unit", "is not key=value"},
      {"modbus-tcp://h:502/path", "no path"},
      {"modbus-rtu://dev/ttyS0", "expected a device path"},
      {"modbus-rtu:///dev/ttyS0?baud=fast", "baud 'fast' is not a number"},
      {"modbus-rtu:///dev/ttyS0?parity=E", "unknown key 'parity'"},
      {"modbus-rtu:///dev/ttyS0?unit=300", "unit 300 outside"},
  };
  for (const auto& [uri, why] : cases) {
    try {
      parse_endpoint_uri(uri);
      ADD_FAILURE() << uri << " was accepted";
    } catch (const UriError& e) {
      EXPECT_NE(std::string(e.what()).find(why), std::string::npos) << uri << ": " << e.what();
      EXPECT_NE(std::string(e.what()).find(uri), std::string::npos) << "names the URI";
    }
  }
}

}  // namespace
}  // namespace hb::modbus
