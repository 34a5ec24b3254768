#include "hb/scpi/endpoint.hpp"

namespace hb::scpi {

namespace {

constexpr std::string_view kKind = "SCPI URI";
constexpr std::string_view kSuppliesScheme = "scpi-supplies://";

}  // namespace

Endpoint parse_endpoint_uri(std::string_view text) {
  const common::Uri uri = common::parse_uri(text, kKind);
  if (uri.scheme == "scpi") {
    if (uri.host.empty()) uri.fail("missing host");
    if (!uri.path.empty()) uri.fail("a TCP URI has no path");
    common::QueryReader q(uri);
    q.finish("scpi takes no query keys");
    TcpEndpoint ep{uri.host};
    if (uri.port) ep.port = *uri.port;
    return ep;
  }
  if (uri.scheme == "scpi-serial") {
    if (!uri.host.empty() || uri.port || uri.path.size() < 2 || uri.path.front() != '/')
      uri.fail("expected a device path: scpi-serial:///dev/ttyX");
    SerialEndpoint ep{uri.path};
    common::QueryReader q(uri);
    if (const auto baud = q.integer("baud", 300, 4000000)) ep.baud = static_cast<int>(*baud);
    q.finish("scpi-serial knows: baud");
    return ep;
  }
  uri.fail("unknown scheme (expected scpi:// or scpi-serial://)");
}

std::string to_uri(const Endpoint& endpoint) {
  if (const auto* tcp = std::get_if<TcpEndpoint>(&endpoint))
    return "scpi://" + common::to_string(common::HostPort{tcp->host, tcp->port});
  const auto& serial = std::get<SerialEndpoint>(endpoint);
  return "scpi-serial://" + serial.device + "?baud=" + std::to_string(serial.baud);
}

std::array<TcpEndpoint, 3> parse_supplies_uri(std::string_view text) {
  if (text.substr(0, kSuppliesScheme.size()) != kSuppliesScheme)
    throw UriError("supplies URI", text,
                   "expected scpi-supplies://HOST:PORT,HOST:PORT,HOST:PORT (x, y, z)");
  std::string_view rest = text.substr(kSuppliesScheme.size());
  std::array<TcpEndpoint, 3> out;
  static constexpr const char* kAxis[] = {"x", "y", "z"};
  for (std::size_t i = 0; i < 3; ++i) {
    const auto comma = rest.find(',');
    if ((i < 2) == (comma == std::string_view::npos))
      throw UriError("supplies URI", text, "expected three HOST:PORT, one per axis (x, y, z)");
    const std::string_view item = rest.substr(0, comma);
    const auto hp = common::parse_host_port(item, std::string("supply ") + kAxis[i]);
    if (hp.port == 0)
      throw UriError("supplies URI", text, std::string("supply ") + kAxis[i] + ": port 0");
    out[i] = TcpEndpoint{hp.host, hp.port};
    rest = comma == std::string_view::npos ? std::string_view{} : rest.substr(comma + 1);
  }
  return out;
}

std::string to_supplies_uri(const std::array<TcpEndpoint, 3>& supplies) {
  std::string out(kSuppliesScheme);
  for (std::size_t i = 0; i < 3; ++i) {
    if (i > 0) out += ',';
    out += common::to_string(common::HostPort{supplies[i].host, supplies[i].port});
  }
  return out;
}

}  // namespace hb::scpi
