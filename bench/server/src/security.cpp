#include "security.hpp"

#include <ifaddrs.h>
#include <netdb.h>
#include <unistd.h>

#include <fstream>
#include <string_view>

#include "hb/common/errors.hpp"
#include "hb/server/server.hpp"

namespace hb::server {

using tcp = boost::asio::ip::tcp;

namespace {

// Equal in time independent of where they differ: a token must not be guessable byte by byte.
bool same_secret(std::string_view a, std::string_view b) {
  unsigned char diff = a.size() == b.size() ? 0 : 1;
  for (std::size_t i = 0; i < a.size(); ++i)
    diff |= static_cast<unsigned char>(a[i] ^ (i < b.size() ? b[i] : 0));
  return diff == 0;
}

}  // namespace

std::optional<Response> check_host(const Request& req, const Security& security) {
  const auto it = req.find(http::field::host);
  if (it == req.end() || it->value().empty())
    return error_response(req, 400, "the request has no Host header");
  // Two would leave open which one a proxy in front and this check each read.
  if (req.count(http::field::host) > 1) {
    auto res = error_response(req, 400, "the request has more than one Host header");
    res.keep_alive(false);
    return res;
  }
  std::string host = lower(std::string(it->value()));
  std::string port;
  if (host.front() == '[') {
    const auto close = host.find(']');
    if (close == std::string::npos) return error_response(req, 400, "malformed Host header");
    if (close + 1 < host.size() && host[close + 1] == ':') port = host.substr(close + 2);
    host = host.substr(1, close - 1);
  } else if (const auto colon = host.rfind(':'); colon != std::string::npos) {
    port = host.substr(colon + 1);
    host = host.substr(0, colon);
  }
  const bool port_ok = port.empty() ? security.port == 80 : port == std::to_string(security.port);
  // A page of another site whose name was made to point here (DNS rebinding) sends that
  // site's name: only this station's own names and addresses are served.
  if (!security.hosts.count(host) || !port_ok)
    return error_response(req, 403,
                          "Host '" + std::string(it->value()) +
                              "' is not this station's name or address (a page of another site "
                              "cannot use the station)");
  return std::nullopt;
}

std::optional<Response> check_token(const Request& req, const Security& security) {
  if (!security.token) return std::nullopt;
  const auto it = req.find(http::field::authorization);
  const std::string_view given = it == req.end()
                                     ? std::string_view()
                                     : std::string_view(it->value().data(), it->value().size());
  // The scheme's name is case-insensitive (RFC 9110 section 11.1): "bearer" is "Bearer".
  constexpr std::string_view kBearer = "bearer ";
  if (given.size() > kBearer.size() &&
      lower(std::string(given.substr(0, kBearer.size()))) == kBearer &&
      same_secret(given.substr(kBearer.size()), *security.token))
    return std::nullopt;
  auto res =
      error_response(req, 401,
                     it == req.end() ? "this station needs its token: Authorization: Bearer TOKEN"
                                     : "wrong token");
  res.set(http::field::www_authenticate, "Bearer realm=\"bench serve\"");
  return res;
}

bool is_json(const Request& req) {
  const auto it = req.find(http::field::content_type);
  if (it == req.end()) return false;
  std::string type = std::string(it->value());
  type = lower(trim(type.substr(0, type.find(';'))));
  return type == "application/json";
}

std::set<std::string> own_hosts(const std::string& listen_host, const tcp::endpoint& bound) {
  std::set<std::string> hosts{lower(listen_host), bound.address().to_string()};
  const auto a = bound.address();
  if (a.is_loopback() || a.is_unspecified()) {
    hosts.insert({"localhost", "127.0.0.1", "::1"});
  }
  if (a.is_unspecified()) {
    char name[256] = {};
    if (gethostname(name, sizeof name - 1) == 0) {
      hosts.insert(lower(name));
      const std::string n = lower(name);
      if (const auto dot = n.find('.'); dot != std::string::npos) hosts.insert(n.substr(0, dot));
    }
    ifaddrs* list = nullptr;
    if (getifaddrs(&list) == 0) {
      for (auto* i = list; i; i = i->ifa_next) {
        if (!i->ifa_addr) continue;
        const int family = i->ifa_addr->sa_family;
        if (family != AF_INET && family != AF_INET6) continue;
        char text[NI_MAXHOST];
        const socklen_t len = family == AF_INET ? sizeof(sockaddr_in) : sizeof(sockaddr_in6);
        if (getnameinfo(i->ifa_addr, len, text, sizeof text, nullptr, 0, NI_NUMERICHOST) == 0) {
          std::string s = text;
          hosts.insert(lower(s.substr(0, s.find('%'))));  // no IPv6 zone
        }
      }
      freeifaddrs(list);
    }
  }
  return hosts;
}

std::string read_token_file(const std::string& path) {
  std::ifstream in(path);
  if (!in) throw common::InputError("--token-file " + path + ": cannot read it");
  std::string line;
  std::getline(in, line);
  line = trim(line);
  if (line.size() < 16)
    throw common::InputError("--token-file " + path +
                             ": the token must be at least 16 characters on its first line (for "
                             "example: openssl rand -hex 16 > " +
                             path + ")");
  if (!printable_text(line) || line.find(' ') != std::string::npos)
    throw common::InputError("--token-file " + path +
                             ": the token must be one word of printable characters");
  return line;
}

}  // namespace hb::server
