#pragma once
// Where a Modbus coil controller is: the URIs of docs/configuration.md and the transport defaults
// of docs/protocols/coil-controller-modbus.md.
#include <cstdint>
#include <stdexcept>
#include <string>
#include <string_view>
#include <variant>

#include "hb/common/uri.hpp"

namespace hb::modbus {

struct TcpEndpoint {
  std::string host;
  std::uint16_t port = 502;
  int unit = 1;
};

struct RtuEndpoint {
  std::string device;  // "/dev/ttyUSB0"
  int baud = 19200;
  char parity = 'N';  // 8N1 by default (the spec's "Transport")
  int data_bits = 8;
  int stop_bits = 1;
  int unit = 1;
};

using Endpoint = std::variant<TcpEndpoint, RtuEndpoint>;

// A malformed URI: "modbus URI 'modbus-tcp://h:0': port 0 outside 1..65535".
using common::UriError;

// modbus-tcp://HOST[:PORT][?unit=N]            (port 502, unit 1 by default)
// modbus-rtu:///dev/ttyX[?baud=B][&unit=N]     (19200 8N1, unit 1 by default)
// Unit ids are 1..247 (the Modbus serial-line address range, kept for TCP too so one
// configuration works behind a gateway). Unknown or repeated query keys are refused.
Endpoint parse_endpoint_uri(std::string_view uri);

// The canonical URI, with every default spelled out.
std::string to_uri(const Endpoint& endpoint);

int unit_of(const Endpoint& endpoint);

}  // namespace hb::modbus
