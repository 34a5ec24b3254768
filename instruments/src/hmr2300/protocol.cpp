#include "hb/hmr2300/protocol.hpp"

#include <algorithm>
#include <cctype>
#include <charconv>

namespace hb::hmr2300 {

namespace {

std::string_view trim(std::string_view s) {
  while (!s.empty() && (s.front() == ' ' || s.front() == '_' || s.front() == '\t')) {
    s.remove_prefix(1);
  }
  while (!s.empty() && (s.back() == ' ' || s.back() == '_' || s.back() == '\t')) {
    s.remove_suffix(1);
  }
  return s;
}

bool iequals_prefix(std::string_view s, std::string_view prefix) {
  if (s.size() < prefix.size()) return false;
  for (std::size_t i = 0; i < prefix.size(); ++i) {
    if (std::toupper(static_cast<unsigned char>(s[i])) !=
        std::toupper(static_cast<unsigned char>(prefix[i]))) {
      return false;
    }
  }
  return true;
}

// Digits only, no sign or spaces: "09" -> 9.
bool parse_uint(std::string_view s, int& out) {
  if (s.empty() || s.size() > 6) return false;
  const auto [end, ec] = std::from_chars(s.data(), s.data() + s.size(), out);
  return ec == std::errc{} && end == s.data() + s.size() && s.front() != '-' && s.front() != '+';
}

}  // namespace

instruments::Vec3 counts_to_nT(const Counts& counts) {
  return {counts[0] * kNanoteslaPerCount, counts[1] * kNanoteslaPerCount,
          counts[2] * kNanoteslaPerCount};
}

std::string command(int device_id, std::string_view body) {
  std::string out = "*";
  out += static_cast<char>('0' + device_id / 10 % 10);
  out += static_cast<char>('0' + device_id % 10);
  out += body;
  out += kCr;
  return out;
}

std::string serial_from_reply(std::string_view reply) {
  const std::size_t hash = reply.rfind('#');
  if (hash != std::string_view::npos) return std::string(trim(reply.substr(hash + 1)));
  const std::size_t colon = reply.rfind(':');
  if (colon != std::string_view::npos) return std::string(trim(reply.substr(colon + 1)));
  reply = trim(reply);
  if (iequals_prefix(reply, "SER")) reply = trim(reply.substr(3));
  return std::string(reply);
}

std::string firmware_from_reply(std::string_view reply) {
  const std::size_t colon = reply.find(':');
  if (colon != std::string_view::npos) return std::string(trim(reply.substr(colon + 1)));
  reply = trim(reply);
  for (std::string_view prefix : {"S/W_vers", "S/W vers", "S/W", "VERS", "VER"}) {
    if (iequals_prefix(reply, prefix)) return std::string(trim(reply.substr(prefix.size())));
  }
  return std::string(reply);
}

Hmr2300Uri parse_uri(std::string_view text) {
  const common::Uri uri = common::parse_uri(text, "hmr2300 URI");
  if (uri.scheme != "hmr2300")
    uri.fail("expected hmr2300:///dev/ttyX?baud=" +
             std::to_string(instruments::kHmr2300.factory_baud) + "&id=00");
  if (!uri.host.empty() || uri.port || uri.path.empty() || uri.path.front() != '/')
    uri.fail("the device path must be absolute, e.g. hmr2300:///dev/ttyUSB0");
  Hmr2300Uri out;
  out.path = uri.path;
  common::QueryReader q(uri);
  if (const auto baud = q.text("baud")) {
    if (!parse_uint(*baud, out.baud) || !instruments::kHmr2300.offers_baud(out.baud))
      uri.fail("baud must be " + instruments::kHmr2300.bauds_text() + ", got '" + *baud + "'");
  }
  if (const auto id = q.text("id")) {
    if (id->size() > 2 || !parse_uint(*id, out.device_id) || out.device_id > 98)
      uri.fail("id must be a device id 00-98, got '" + *id + "'");
  }
  q.finish("known: baud, id");
  return out;
}

}  // namespace hb::hmr2300
