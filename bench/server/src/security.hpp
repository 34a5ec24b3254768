#pragma once
// Who may use the station: requests that name this station as their Host (no DNS
// rebinding), that carry its token when it has one, and mutating requests that say they are
// JSON (no form of another site).
#include <boost/asio/ip/tcp.hpp>
#include <optional>
#include <set>
#include <string>

#include "hb/server/server.hpp"
#include "http_message.hpp"

namespace hb::server {

struct Security {
  std::optional<std::string> token;
  std::vector<StationUser> users;
  std::set<std::string> hosts;  // names and addresses of this station, lower case, no port
  unsigned short port = 0;
};

// A refusal (400, 403) unless the Host header names this station and its port.
std::optional<Response> check_host(const Request& req, const Security& security);
// A refusal (401) unless the request carries the station's token, when it has one.
std::optional<Response> check_token(const Request& req, const Security& security);
// The person whose token the request carries; none for the station's single token or none.
const StationUser* user_of(const Request& req, const Security& security);
// The request says its body is JSON (Content-Type: application/json).
bool is_json(const Request& req);

// Every name and address this station answers to: what --listen named, the address it is
// bound to, and for loopback or every-interface addresses the machine's own names and
// addresses.
std::set<std::string> own_hosts(const std::string& listen_host,
                                const boost::asio::ip::tcp::endpoint& bound);

}  // namespace hb::server
