#pragma once
// Where a SCPI instrument is: the URIs of docs/cage.md. Raw TCP ("socket" port, 5025 by
// convention) or a serial line.
#include <array>
#include <cstdint>
#include <string>
#include <string_view>
#include <variant>

#include "hb/common/uri.hpp"

namespace hb::scpi {

struct TcpEndpoint {
  std::string host;
  std::uint16_t port = 5025;
};

struct SerialEndpoint {
  std::string device;  // "/dev/ttyUSB0"
  int baud = 9600;     // 8N1, no flow control
};

using Endpoint = std::variant<TcpEndpoint, SerialEndpoint>;
using common::UriError;

// scpi://HOST[:PORT]                    (port 5025 by default)
// scpi-serial:///dev/ttyX[?baud=B]      (9600 8N1 by default)
Endpoint parse_endpoint_uri(std::string_view uri);
std::string to_uri(const Endpoint& endpoint);

// scpi-supplies://HOST:PORT,HOST:PORT,HOST:PORT: the x, y and z supplies, over TCP, each port
// required.
std::array<TcpEndpoint, 3> parse_supplies_uri(std::string_view uri);
std::string to_supplies_uri(const std::array<TcpEndpoint, 3>& supplies);

}  // namespace hb::scpi
