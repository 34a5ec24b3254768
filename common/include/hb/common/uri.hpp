#pragma once
// Addresses people type: instrument URIs (modbus-tcp://HOST:PORT?unit=1,
// hmr2300:///dev/ttyUSB0?baud=9600&id=00, postgresql://…) and listen addresses (HOST:PORT).
// RFC 3986 parsing is Boost.URL's; this header adds the checks every address needs and one
// error kind, so a malformed address reads the same wherever it was given.
#include <cstdint>
#include <optional>
#include <stdexcept>
#include <string>
#include <string_view>
#include <utility>
#include <vector>

namespace hb::common {

// "modbus URI 'modbus-tcp://h:0': port 0 outside 1..65535". `kind` names the address
// ("modbus URI", "--listen"), so the message says which setting is wrong.
class UriError : public std::invalid_argument {
 public:
  UriError(std::string_view kind, std::string_view text, const std::string& why);
};

struct Uri {
  std::string text;    // as given, for messages
  std::string kind;    // as given to parse_uri, for messages
  std::string scheme;  // lower case
  bool has_authority = false;
  std::string host;  // decoded; an IPv6 address without its brackets
  std::optional<std::uint16_t> port;
  std::string path;                                        // decoded
  std::vector<std::pair<std::string, std::string>> query;  // decoded, in order

  [[noreturn]] void fail(const std::string& why) const;
};

// Parses an absolute URI. Refuses what no address of ours may hold: a fragment, a query item
// that is not key=value, and a key given twice. `kind` names it in errors.
Uri parse_uri(std::string_view text, std::string_view kind);

// Reads a URI's query items one key at a time, then refuses any key not read.
class QueryReader {
 public:
  explicit QueryReader(const Uri& uri) : uri_(uri) {}
  std::optional<std::string> text(std::string_view key);
  // A whole number in [lo, hi]: "unit 0 outside 1..247", "baud 'fast' is not a number".
  std::optional<long> integer(std::string_view key, long lo, long hi);
  // Throws for the first key not read: "unknown key 'x' (modbus-tcp knows: unit)".
  void finish(std::string_view known);

 private:
  const Uri& uri_;
  std::vector<std::string> read_;
};

// HOST:PORT, [IPv6]:PORT; port 0 lets the system choose.
struct HostPort {
  std::string host;
  std::uint16_t port = 0;
};
HostPort parse_host_port(std::string_view text, std::string_view kind);

// "HOST:PORT", bracketing an IPv6 host.
std::string to_string(const HostPort& hp);

}  // namespace hb::common
