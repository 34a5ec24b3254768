#pragma once
// The station's HTTP messages: the request and response types of every connection, and the
// responses every part of the HTTP side answers with (the same headers on each).
#include <boost/beast/http.hpp>
#include <string>

#include <nlohmann/json.hpp>

namespace hb::server {

namespace http = boost::beast::http;

using Request = http::request<http::string_body>;
using Response = http::response<http::string_body>;

std::string lower(std::string s);
std::string trim(std::string s);  // without the spaces, tabs and line ends around it

// Text an operator typed: printable, no control characters (a newline in a serial would
// break the report's table and the log's lines).
bool printable_text(const std::string& s);

// The response to `req` (its HTTP version and keep-alive) with the station's headers.
Response make_response(const Request& req, http::status status, std::string content_type,
                       std::string body);
Response json_response(const Request& req, unsigned status, const nlohmann::json& body);
// {"error": message}
Response error_response(const Request& req, unsigned status, const std::string& message);

}  // namespace hb::server
