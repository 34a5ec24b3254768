#include "http_message.hpp"

#include <algorithm>
#include <cctype>

namespace hb::server {

using nlohmann::json;

std::string lower(std::string s) {
  std::transform(s.begin(), s.end(), s.begin(),
                 [](unsigned char c) { return static_cast<char>(std::tolower(c)); });
  return s;
}

std::string trim(std::string s) {
  const auto first = s.find_first_not_of(" \t\r\n");
  if (first == std::string::npos) return "";
  const auto last = s.find_last_not_of(" \t\r\n");
  return s.substr(first, last - first + 1);
}

bool printable_text(const std::string& s) {
  return std::none_of(s.begin(), s.end(), [](unsigned char c) { return c < 0x20 || c == 0x7f; });
}

Response make_response(const Request& req, http::status status, std::string content_type,
                       std::string body) {
  Response res{status, req.version()};
  res.set(http::field::server, "bench serve");
  res.set(http::field::content_type, content_type);
  res.set("X-Content-Type-Options", "nosniff");
  res.set("Referrer-Policy", "no-referrer");
  res.set("X-Frame-Options", "DENY");
  res.set(http::field::cache_control, "no-store");
  res.keep_alive(req.keep_alive());
  res.body() = std::move(body);
  res.prepare_payload();
  return res;
}

Response json_response(const Request& req, unsigned status, const json& body) {
  return make_response(req, static_cast<http::status>(status), "application/json; charset=utf-8",
                       body.dump(-1, ' ', false, json::error_handler_t::replace) + "\n");
}

Response error_response(const Request& req, unsigned status, const std::string& message) {
  return json_response(req, status, json{{"error", message}});
}

}  // namespace hb::server
