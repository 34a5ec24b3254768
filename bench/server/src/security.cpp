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

namespace {

// The bearer token a request carries, or none.
std::optional<std::string_view> bearer(const Request& req) {
  const auto it = req.find(http::field::authorization);
  if (it == req.end()) return std::nullopt;
  const std::string_view given(it->value().data(), it->value().size());
  // The scheme's name is case-insensitive (RFC 9110 section 11.1): "bearer" is "Bearer".
  constexpr std::string_view kBearer = "bearer ";
  if (given.size() <= kBearer.size() ||
      lower(std::string(given.substr(0, kBearer.size()))) != kBearer)
    return std::nullopt;
  return given.substr(kBearer.size());
}

}  // namespace

const StationUser* user_of(const Request& req, const Security& security) {
  const auto given = bearer(req);
  if (!given) return nullptr;
  const StationUser* found = nullptr;
  // Every token compared, so the time taken says nothing of which one matched.
  for (const auto& u : security.users)
    if (same_secret(*given, u.token)) found = &u;
  return found;
}

std::optional<Response> check_token(const Request& req, const Security& security) {
  if (!security.token && security.users.empty()) return std::nullopt;
  const auto it = req.find(http::field::authorization);
  const auto given = bearer(req);
  if (given && ((security.token && same_secret(*given, *security.token)) || user_of(req, security)))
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

std::vector<StationUser> read_station_users(const std::string& path) {
  std::ifstream in(path);
  if (!in) throw common::InputError("--token-file " + path + ": cannot read it");
  std::vector<StationUser> users;
  std::string line;
  for (int n = 1; std::getline(in, line); ++n) {
    line = trim(line);
    if (line.empty() || line.front() == '#') continue;
    const auto first = line.find(' ');
    // One word: the file of a single token, read by read_token_file.
    if (first == std::string::npos && users.empty()) return {};
    const auto where = "--token-file " + path + ":" + std::to_string(n);
    if (first == std::string::npos) throw common::InputError(where + ": a line is TOKEN ROLE NAME");
    const auto second = line.find(' ', first + 1);
    StationUser u;
    u.token = line.substr(0, first);
    u.role = second == std::string::npos ? "" : line.substr(first + 1, second - first - 1);
    u.name = second == std::string::npos ? "" : trim(line.substr(second + 1));
    if (u.token.size() < 16 || !printable_text(u.token))
      throw common::InputError(where + ": the token must be at least 16 printable characters");
    if (u.role != "operator" && u.role != "approver")
      throw common::InputError(where + ": the role is operator or approver, not '" + u.role + "'");
    if (u.name.empty())
      throw common::InputError(where + ": the line names nobody (TOKEN ROLE NAME)");
    users.push_back(u);
  }
  return users;
}

}  // namespace hb::server
