#include "hb/modbus/endpoint.hpp"

#include <charconv>
#include <set>

namespace hb::modbus {

namespace {

constexpr std::string_view kTcpScheme = "modbus-tcp://";
constexpr std::string_view kRtuScheme = "modbus-rtu://";

[[noreturn]] void fail(std::string_view uri, const std::string& why) {
  throw UriError("modbus URI '" + std::string(uri) + "': " + why);
}

long parse_number(std::string_view uri, std::string_view key, std::string_view text, long lo,
                  long hi) {
  long value = 0;
  const auto [end, ec] = std::from_chars(text.data(), text.data() + text.size(), value);
  if (text.empty() || ec != std::errc{} || end != text.data() + text.size()) {
    fail(uri, std::string(key) + " '" + std::string(text) + "' is not a number");
  }
  if (value < lo || value > hi) {
    fail(uri, std::string(key) + " " + std::to_string(value) + " outside " + std::to_string(lo) +
                  ".." + std::to_string(hi));
  }
  return value;
}

// Calls `apply(key, value)` for each key=value of the query; refuses repeats and empty keys.
template <class Apply>
void for_each_query_item(std::string_view uri, std::string_view query, Apply apply) {
  std::set<std::string, std::less<>> seen;
  while (!query.empty()) {
    const auto amp = query.find('&');
    const std::string_view item = query.substr(0, amp);
    query = amp == std::string_view::npos ? std::string_view{} : query.substr(amp + 1);
    const auto eq = item.find('=');
    if (eq == std::string_view::npos || eq == 0) {
      fail(uri, "query item '" + std::string(item) + "' is not key=value");
    }
    const std::string_view key = item.substr(0, eq);
    if (!seen.insert(std::string(key)).second) fail(uri, "repeated key '" + std::string(key) + "'");
    apply(key, item.substr(eq + 1));
  }
}

TcpEndpoint parse_tcp(std::string_view uri, std::string_view rest) {
  const auto q = rest.find('?');
  std::string_view authority = rest.substr(0, q);
  const std::string_view query = q == std::string_view::npos ? "" : rest.substr(q + 1);
  if (authority.find('/') != std::string_view::npos) fail(uri, "a TCP URI has no path");
  TcpEndpoint ep;
  std::string_view port_text;
  if (!authority.empty() && authority.front() == '[') {  // [IPv6]:port
    const auto close = authority.find(']');
    if (close == std::string_view::npos) fail(uri, "unclosed '[' in host");
    ep.host = std::string(authority.substr(1, close - 1));
    const std::string_view after = authority.substr(close + 1);
    if (!after.empty()) {
      if (after.front() != ':') fail(uri, "expected ':PORT' after ']'");
      port_text = after.substr(1);
      if (port_text.empty()) fail(uri, "empty port");
    }
  } else {
    const auto colon = authority.find(':');
    ep.host = std::string(authority.substr(0, colon));
    if (colon != std::string_view::npos) {
      port_text = authority.substr(colon + 1);
      if (port_text.empty()) fail(uri, "empty port");
    }
  }
  if (ep.host.empty()) fail(uri, "missing host");
  if (!port_text.empty())
    ep.port = static_cast<std::uint16_t>(parse_number(uri, "port", port_text, 1, 65535));
  for_each_query_item(uri, query, [&](std::string_view key, std::string_view value) {
    if (key == "unit") {
      ep.unit = static_cast<int>(parse_number(uri, "unit", value, 1, 247));
    } else {
      fail(uri, "unknown key '" + std::string(key) + "' (modbus-tcp knows: unit)");
    }
  });
  return ep;
}

RtuEndpoint parse_rtu(std::string_view uri, std::string_view rest) {
  const auto q = rest.find('?');
  const std::string_view path = rest.substr(0, q);
  const std::string_view query = q == std::string_view::npos ? "" : rest.substr(q + 1);
  // modbus-rtu:///dev/ttyX: the authority is empty, so what follows "//" is an absolute path.
  if (path.empty() || path.front() != '/') {
    fail(uri, "expected a device path: modbus-rtu:///dev/ttyX");
  }
  if (path.size() == 1) fail(uri, "empty device path");
  RtuEndpoint ep;
  ep.device = std::string(path);
  for_each_query_item(uri, query, [&](std::string_view key, std::string_view value) {
    if (key == "baud") {
      ep.baud = static_cast<int>(parse_number(uri, "baud", value, 300, 4000000));
    } else if (key == "unit") {
      ep.unit = static_cast<int>(parse_number(uri, "unit", value, 1, 247));
    } else {
      fail(uri, "unknown key '" + std::string(key) + "' (modbus-rtu knows: baud, unit)");
    }
  });
  return ep;
}

}  // namespace

Endpoint parse_endpoint_uri(std::string_view uri) {
  if (uri.starts_with(kTcpScheme)) return parse_tcp(uri, uri.substr(kTcpScheme.size()));
  if (uri.starts_with(kRtuScheme)) return parse_rtu(uri, uri.substr(kRtuScheme.size()));
  fail(uri, "unknown scheme (expected modbus-tcp:// or modbus-rtu://)");
}

std::string to_uri(const Endpoint& endpoint) {
  if (const auto* tcp = std::get_if<TcpEndpoint>(&endpoint)) {
    const bool v6 = tcp->host.find(':') != std::string::npos;
    return "modbus-tcp://" + (v6 ? "[" + tcp->host + "]" : tcp->host) + ":" +
           std::to_string(tcp->port) + "?unit=" + std::to_string(tcp->unit);
  }
  const auto& rtu = std::get<RtuEndpoint>(endpoint);
  return "modbus-rtu://" + rtu.device + "?baud=" + std::to_string(rtu.baud) +
         "&unit=" + std::to_string(rtu.unit);
}

int unit_of(const Endpoint& endpoint) {
  return std::visit([](const auto& ep) { return ep.unit; }, endpoint);
}

}  // namespace hb::modbus
