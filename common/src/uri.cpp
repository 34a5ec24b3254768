#include "hb/common/uri.hpp"

#include <algorithm>
#include <charconv>

#include <boost/url/parse.hpp>
#include <boost/url/url_view.hpp>

namespace hb::common {

namespace {

long to_number(const Uri& uri, std::string_view key, std::string_view text, long lo, long hi) {
  long value = 0;
  const auto [end, ec] = std::from_chars(text.data(), text.data() + text.size(), value);
  if (text.empty() || ec != std::errc{} || end != text.data() + text.size())
    uri.fail(std::string(key) + " '" + std::string(text) + "' is not a number");
  if (value < lo || value > hi)
    uri.fail(std::string(key) + " " + std::to_string(value) + " outside " + std::to_string(lo) +
             ".." + std::to_string(hi));
  return value;
}

}  // namespace

UriError::UriError(std::string_view kind, std::string_view text, const std::string& why)
    : std::invalid_argument(std::string(kind) + " '" + std::string(text) + "': " + why) {}

void Uri::fail(const std::string& why) const { throw UriError(kind, text, why); }

Uri parse_uri(std::string_view text, std::string_view kind) {
  Uri out;
  out.text = std::string(text);
  out.kind = std::string(kind);
  const auto parsed = boost::urls::parse_uri(text);
  if (!parsed) {
    // Boost.URL says only that the grammar did not match; the common mistakes get words.
    if (text.find("://") == std::string_view::npos) out.fail("expected SCHEME://…");
    out.fail("not a valid URI (" + parsed.error().message() + ")");
  }
  const boost::urls::url_view& u = *parsed;
  out.scheme = std::string(u.scheme());
  std::transform(out.scheme.begin(), out.scheme.end(), out.scheme.begin(),
                 [](unsigned char c) { return static_cast<char>(std::tolower(c)); });
  out.has_authority = u.has_authority();
  out.host = std::string(u.host_address());
  // After an authority a path starts with '/'. Boost.URL 1.81 splits "h:12ab" into port "12"
  // and path "ab" instead of refusing it; either way the port is what is wrong.
  if (u.has_authority() && !u.path().empty() && u.path().front() != '/') {
    if (u.has_port())
      out.fail("port '" + std::string(u.port()) + std::string(u.path()) + "' is not a number");
    out.fail("malformed host '" + std::string(u.encoded_authority()) + std::string(u.path()) + "'");
  }
  if (u.has_port()) {
    if (u.port().empty()) out.fail("empty port");
    out.port = static_cast<std::uint16_t>(to_number(out, "port", u.port(), 1, 65535));
  }
  out.path = std::string(u.path());
  if (u.has_fragment()) out.fail("a '#' fragment has no meaning here");
  if (u.has_query()) {
    for (const auto& p : u.params()) {
      if (!p.has_value || p.key.empty())
        out.fail("query item '" + std::string(p.key) + "' is not key=value");
      const bool repeated = std::any_of(out.query.begin(), out.query.end(),
                                        [&](const auto& kv) { return kv.first == p.key; });
      if (repeated) out.fail("repeated key '" + std::string(p.key) + "'");
      out.query.emplace_back(std::string(p.key), std::string(p.value));
    }
  }
  return out;
}

std::optional<std::string> QueryReader::text(std::string_view key) {
  read_.emplace_back(key);
  for (const auto& [k, v] : uri_.query)
    if (k == key) return v;
  return std::nullopt;
}

std::optional<long> QueryReader::integer(std::string_view key, long lo, long hi) {
  const auto v = text(key);
  if (!v) return std::nullopt;
  return to_number(uri_, key, *v, lo, hi);
}

void QueryReader::finish(std::string_view known) {
  for (const auto& [k, v] : uri_.query)
    if (std::find(read_.begin(), read_.end(), k) == read_.end())
      uri_.fail("unknown key '" + k + "' (" + std::string(known) + ")");
}

HostPort parse_host_port(std::string_view text, std::string_view kind) {
  auto fail = [&](const std::string& why) -> HostPort { throw UriError(kind, text, why); };
  const auto parsed = boost::urls::parse_authority(text);
  if (!parsed || parsed->has_userinfo()) return fail("expected HOST:PORT");
  HostPort hp;
  hp.host = std::string(parsed->host_address());
  if (hp.host.empty()) return fail("expected HOST:PORT (no host)");
  if (!parsed->has_port() || parsed->port().empty()) return fail("expected HOST:PORT (no port)");
  const std::string_view port = parsed->port();
  long value = 0;
  const auto [end, ec] = std::from_chars(port.data(), port.data() + port.size(), value);
  if (ec != std::errc{} || end != port.data() + port.size() || value < 0 || value > 65535)
    return fail("port must be 0..65535, got '" + std::string(port) + "'");
  hp.port = static_cast<std::uint16_t>(value);
  return hp;
}

std::string to_string(const HostPort& hp) {
  const bool v6 = hp.host.find(':') != std::string::npos;
  return (v6 ? "[" + hp.host + "]" : hp.host) + ":" + std::to_string(hp.port);
}

}  // namespace hb::common
