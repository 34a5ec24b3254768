#include "hb/modbus/endpoint.hpp"

namespace hb::modbus {

namespace {

constexpr std::string_view kKind = "modbus URI";
// Unit ids are the Modbus serial-line address range, for TCP too (one configuration works
// behind a gateway).
constexpr long kMinUnit = 1, kMaxUnit = 247;

TcpEndpoint tcp(const common::Uri& uri) {
  if (uri.host.empty()) uri.fail("missing host");
  if (!uri.path.empty()) uri.fail("a TCP URI has no path");
  TcpEndpoint ep;
  ep.host = uri.host;
  if (uri.port) ep.port = *uri.port;
  common::QueryReader q(uri);
  if (const auto unit = q.integer("unit", kMinUnit, kMaxUnit)) ep.unit = static_cast<int>(*unit);
  q.finish("modbus-tcp knows: unit");
  return ep;
}

RtuEndpoint rtu(const common::Uri& uri) {
  // modbus-rtu:///dev/ttyX: an empty authority, then the device's absolute path.
  if (!uri.host.empty() || uri.port || uri.path.empty() || uri.path.front() != '/')
    uri.fail("expected a device path: modbus-rtu:///dev/ttyX");
  if (uri.path.size() == 1) uri.fail("empty device path");
  RtuEndpoint ep;
  ep.device = uri.path;
  common::QueryReader q(uri);
  if (const auto baud = q.integer("baud", 300, 4000000)) ep.baud = static_cast<int>(*baud);
  if (const auto unit = q.integer("unit", kMinUnit, kMaxUnit)) ep.unit = static_cast<int>(*unit);
  q.finish("modbus-rtu knows: baud, unit");
  return ep;
}

}  // namespace

Endpoint parse_endpoint_uri(std::string_view text) {
  const common::Uri uri = common::parse_uri(text, kKind);
  if (uri.scheme == "modbus-tcp") return tcp(uri);
  if (uri.scheme == "modbus-rtu") return rtu(uri);
  uri.fail("unknown scheme (expected modbus-tcp:// or modbus-rtu://)");
}

std::string to_uri(const Endpoint& endpoint) {
  if (const auto* tcp = std::get_if<TcpEndpoint>(&endpoint))
    return "modbus-tcp://" + common::to_string(common::HostPort{tcp->host, tcp->port}) +
           "?unit=" + std::to_string(tcp->unit);
  const auto& rtu = std::get<RtuEndpoint>(endpoint);
  return "modbus-rtu://" + rtu.device + "?baud=" + std::to_string(rtu.baud) +
         "&unit=" + std::to_string(rtu.unit);
}

int unit_of(const Endpoint& endpoint) {
  return std::visit([](const auto& ep) { return ep.unit; }, endpoint);
}

}  // namespace hb::modbus
