// The station's HTTP side: one Asio thread serves the page, the API and the live feed. It
// never waits for the run (which has its own thread) and the run never waits for it; a page
// that is slow, stalled or gone costs only its own connection.
#include <ifaddrs.h>
#include <netdb.h>
#include <unistd.h>

#include <algorithm>
#include <atomic>
#include <boost/asio/ip/tcp.hpp>
#include <boost/asio/post.hpp>
#include <boost/asio/signal_set.hpp>
#include <boost/asio/steady_timer.hpp>
#include <boost/asio/write.hpp>
#include <boost/beast/core.hpp>
#include <boost/beast/http.hpp>
#include <boost/url/parse.hpp>
#include <csignal>
#include <cstdio>
#include <fstream>
#include <iostream>
#include <memory>
#include <set>
#include <sstream>

#include <fmt/format.h>

#include "api.hpp"
#include "assets.hpp"
#include "event_hub.hpp"
#include "hb/app/files.hpp"
#include "hb/app/session.hpp"
#include "hb/common/errors.hpp"
#include "hb/common/uri.hpp"
#include "hb/report/formats.hpp"
#include "hb/server/server.hpp"
#include "run_coordinator.hpp"

namespace hb::server {

namespace asio = boost::asio;
namespace beast = boost::beast;
namespace http = beast::http;
using tcp = asio::ip::tcp;
using nlohmann::json;

namespace {

constexpr std::size_t kMaxBody = 64 * 1024;
constexpr std::size_t kMaxHeader = 16 * 1024;
constexpr auto kRequestTimeout = std::chrono::seconds(30);
// A page's live feed: a comment this often keeps proxies and the browser from taking a quiet
// bench for a dead connection, and shows a vanished one; a write that cannot finish within
// kStalledWrite means nobody reads it.
constexpr auto kKeepAlive = std::chrono::seconds(15);
constexpr auto kStalledWrite = std::chrono::seconds(60);
constexpr std::size_t kMaxTextField = 200;
constexpr std::size_t kMaxAnswer = 1000;

using Request = http::request<http::string_body>;
using Response = http::response<http::string_body>;

struct Security {
  std::optional<std::string> token;
  std::set<std::string> hosts;  // names and addresses of this station, lower case, no port
  unsigned short port = 0;
};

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

// Equal in time independent of where they differ: a token must not be guessable byte by byte.
bool same_secret(std::string_view a, std::string_view b) {
  unsigned char diff = a.size() == b.size() ? 0 : 1;
  for (std::size_t i = 0; i < a.size(); ++i)
    diff |= static_cast<unsigned char>(a[i] ^ (i < b.size() ? b[i] : 0));
  return diff == 0;
}

// Text an operator typed: printable, no control characters (a newline in a serial would
// break the report's table and the log's lines).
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

// What an API handler gives back: a response now, a response later (a run being started),
// or the live feed.
struct Outcome {
  std::optional<Response> now;
  bool deferred = false;
  bool events = false;
};

class Api;

class Session : public std::enable_shared_from_this<Session> {
 public:
  Session(tcp::socket socket, Api& api) : stream_(std::move(socket)), api_(api) {}
  void start() { read_request(); }

  // A response that comes from another thread (the run's start), sent from the I/O thread.
  void send_later(Response res) {
    auto self = shared_from_this();
    asio::post(stream_.get_executor(),
               [self, res = std::move(res)]() mutable { self->send(std::move(res)); });
  }
  void start_events();
  void send(Response res);

 private:
  void read_request();
  void on_read(beast::error_code ec);
  void close();
  void wake();
  void drain();
  void keep_alive();
  void watch_disconnect();

  beast::tcp_stream stream_;
  Api& api_;
  beast::flat_buffer buffer_;
  std::optional<http::request_parser<http::string_body>> parser_;
  std::shared_ptr<Response> response_;
  // The live feed
  std::shared_ptr<EventHub::Client> client_;
  std::atomic<bool> drain_posted_{false};
  bool writing_ = false;
  std::string pending_;
  std::shared_ptr<std::string> out_;
  std::optional<asio::steady_timer> keep_alive_timer_;
  std::optional<asio::steady_timer> stall_timer_;
  std::array<char, 64> sink_{};
  bool closed_ = false;
};

class Api {
 public:
  Api(RunCoordinator& station, EventHub& hub, db::RunReader& store, Security security)
      : station_(station), hub_(hub), store_(store), security_(std::move(security)) {}

  Security& security() { return security_; }
  EventHub& hub() { return hub_; }
  RunCoordinator& station() { return station_; }
  bool shutting_down = false;

  Outcome handle(const Request& req, const std::shared_ptr<Session>& session);

 private:
  std::optional<Response> check_host(const Request& req) const;
  std::optional<Response> check_token(const Request& req) const;
  Outcome api(const Request& req, const std::vector<std::string>& segments,
              const boost::urls::url_view& url, const std::shared_ptr<Session>& session);
  Response status(const Request& req);
  Response runs(const Request& req, const boost::urls::url_view& url);
  Outcome start_run(const Request& req, const json& body, const std::shared_ptr<Session>& session);
  Response run(const Request& req, int64_t id);
  Response report(const Request& req, int64_t id, const std::string& format);
  Response abort(const Request& req, int64_t id, const json& body);
  Response prompt(const Request& req, const json& body);
  Response asset(const Request& req, const std::string& path);

  RunCoordinator& station_;
  EventHub& hub_;
  db::RunReader& store_;
  Security security_;
};

// --- security ---

std::optional<Response> Api::check_host(const Request& req) const {
  const auto it = req.find(http::field::host);
  if (it == req.end() || it->value().empty())
    return error_response(req, 400, "the request has no Host header");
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
  const bool port_ok = port.empty() ? security_.port == 80 : port == std::to_string(security_.port);
  // A page of another site whose name was made to point here (DNS rebinding) sends that
  // site's name: only this station's own names and addresses are served.
  if (!security_.hosts.count(host) || !port_ok)
    return error_response(req, 403,
                          "Host '" + std::string(it->value()) +
                              "' is not this station's name or address (a page of another site "
                              "cannot use the station)");
  return std::nullopt;
}

std::optional<Response> Api::check_token(const Request& req) const {
  if (!security_.token) return std::nullopt;
  const auto it = req.find(http::field::authorization);
  const std::string_view given = it == req.end()
                                     ? std::string_view()
                                     : std::string_view(it->value().data(), it->value().size());
  constexpr std::string_view kBearer = "Bearer ";
  if (given.size() > kBearer.size() && given.substr(0, kBearer.size()) == kBearer &&
      same_secret(given.substr(kBearer.size()), *security_.token))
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

// --- routing ---

Outcome Api::handle(const Request& req, const std::shared_ptr<Session>& session) {
  if (auto refused = check_host(req)) return {std::move(refused)};
  const auto parsed = boost::urls::parse_origin_form(req.target());
  if (!parsed) return {error_response(req, 400, "malformed request target")};
  const boost::urls::url_view url = *parsed;
  std::vector<std::string> segments;
  for (const auto& s : url.segments()) segments.emplace_back(s);
  if (!segments.empty() && segments.front() == "api") {
    if (auto refused = check_token(req)) return {std::move(refused)};
    return api(req, segments, url, session);
  }
  // The page and its files: nothing else is served, so no path can reach outside them.
  if (req.method() != http::verb::get)
    return {error_response(req, 405, "only GET is served outside /api/")};
  return {asset(req, url.path())};
}

Response Api::asset(const Request& req, const std::string& path) {
  const Asset* a = find_asset(path);
  if (!a) return error_response(req, 404, "not found: " + path);
  auto res =
      make_response(req, http::status::ok, std::string(a->content_type), std::string(a->data));
  res.set(http::field::cache_control, "no-cache");
  // The page runs its own files only; the reports it opens keep their inline styles.
  res.set("Content-Security-Policy",
          "default-src 'self'; script-src 'self'; style-src 'self' 'unsafe-inline'; "
          "img-src 'self' data: blob:; connect-src 'self'; frame-ancestors 'none'; "
          "base-uri 'none'; form-action 'none'");
  return res;
}

std::optional<int64_t> run_id_of(const std::string& s) {
  if (s.empty() || s.size() > 18 || !std::all_of(s.begin(), s.end(), ::isdigit))
    return std::nullopt;
  const auto id = std::stoll(s);
  if (id <= 0) return std::nullopt;
  return id;
}

Outcome Api::api(const Request& req, const std::vector<std::string>& seg,
                 const boost::urls::url_view& url, const std::shared_ptr<Session>& session) {
  const auto method = req.method();
  const bool get = method == http::verb::get;
  const bool post = method == http::verb::post;
  auto not_allowed = [&](const char* allow) {
    auto res = error_response(req, 405,
                              std::string(req.method_string()) + " is not allowed on " +
                                  std::string(url.path()) + " (allowed: " + allow + ")");
    res.set(http::field::allow, allow);
    return Outcome{std::move(res)};
  };
  // A mutating request must say it is JSON: a form of another site cannot send that without
  // the browser asking this station first (CORS), which it never allows.
  auto body = [&]() -> std::optional<json> {
    if (req.body().empty()) return json::object();
    try {
      return json::parse(req.body());
    } catch (const json::exception&) {
      return std::nullopt;
    }
  };
  auto mutating = [&](auto&& call) -> Outcome {
    if (!is_json(req))
      return {error_response(req, 415,
                             "a " + std::string(req.method_string()) +
                                 " request must be Content-Type: application/json")};
    const auto j = body();
    if (!j) return {error_response(req, 400, "the body is not JSON")};
    if (!j->is_object()) return {error_response(req, 400, "the body must be a JSON object")};
    return call(*j);
  };

  const std::size_t n = seg.size();
  if (n == 2 && seg[1] == "status") {
    if (!get) return not_allowed("GET");
    return {status(req)};
  }
  if (n == 2 && seg[1] == "recipes") {
    if (!get) return not_allowed("GET");
    return {json_response(
        req, 200, {{"folder", station_.options().recipes_dir}, {"recipes", station_.recipes()}})};
  }
  if (n == 2 && seg[1] == "events") {
    if (!get) return not_allowed("GET");
    return {std::nullopt, false, true};
  }
  if (n == 2 && seg[1] == "prompt") {
    if (!post) return not_allowed("POST");
    return mutating([&](const json& j) { return Outcome{prompt(req, j)}; });
  }
  if (n >= 2 && seg[1] == "runs") {
    if (n == 2) {
      if (get) return {runs(req, url)};
      if (post) return mutating([&](const json& j) { return start_run(req, j, session); });
      return not_allowed("GET, POST");
    }
    const auto id = run_id_of(seg[2]);
    if (!id) return {error_response(req, 400, "'" + seg[2] + "' is not a run id")};
    if (n == 3) {
      if (!get) return not_allowed("GET");
      return {run(req, *id)};
    }
    if (n == 4 && seg[3] == "abort") {
      if (!post) return not_allowed("POST");
      return mutating([&](const json& j) { return Outcome{abort(req, *id, j)}; });
    }
    if (n == 4 && seg[3].starts_with("report.")) {
      if (!get) return not_allowed("GET");
      return {report(req, *id, seg[3].substr(7))};
    }
  }
  return {error_response(req, 404, "no such endpoint: " + std::string(url.path()))};
}

// --- handlers ---

Response Api::status(const Request& req) {
  json j = station_.status();
  j["station"]["token"] = security_.token.has_value();
  j["station"]["clients"] = hub_.clients();
  return json_response(req, 200, j);
}

Response Api::runs(const Request& req, const boost::urls::url_view& url) {
  std::optional<std::string> serial, search;
  std::size_t limit = 50;
  for (const auto& p : url.params()) {
    if (p.key == "serial") {
      serial = p.value;
    } else if (p.key == "q") {
      search = p.value;
    } else if (p.key == "limit") {
      const std::string v = p.value;
      if (v.empty() || v.size() > 6 || !std::all_of(v.begin(), v.end(), ::isdigit) || v == "0")
        return error_response(req, 400, "limit must be a whole number from 1 to 999999");
      limit = static_cast<std::size_t>(std::stoul(v));
    } else {
      return error_response(
          req, 400,
          "unknown query parameter '" + std::string(p.key) + "' (known: serial, q, limit)");
    }
  }
  return json_response(req, 200, {{"runs", run_list(store_, serial, search, limit)}});
}

// A text field of a request body: absent, or a string within `max` characters without
// control characters; `error` says what is wrong otherwise.
std::optional<std::string> text_field(const json& body, const char* key, std::size_t max,
                                      std::string& error) {
  const auto it = body.find(key);
  if (it == body.end() || it->is_null()) return std::nullopt;
  if (!it->is_string()) {
    error = std::string(key) + " must be a string";
    return std::nullopt;
  }
  std::string s = trim(it->get<std::string>());
  if (s.size() > max)
    error = fmt::format("{} must be at most {} characters", key, max);
  else if (!printable_text(s))
    error = std::string(key) + " must not contain control characters";
  return s;
}

std::string unknown_key(const json& body, std::initializer_list<const char*> known) {
  for (const auto& [key, value] : body.items()) {
    if (std::none_of(known.begin(), known.end(), [&](const char* k) { return key == k; })) {
      std::string list;
      for (const char* k : known) list += std::string(list.empty() ? "" : ", ") + k;
      return "unknown key '" + key + "' (known: " + list + ")";
    }
  }
  return "";
}

Outcome Api::start_run(const Request& req, const json& body,
                       const std::shared_ptr<Session>& session) {
  if (const auto e = unknown_key(body, {"recipe", "serial", "operator"}); !e.empty())
    return {error_response(req, 400, e)};
  const auto recipe = body.find("recipe");
  if (recipe == body.end() || !recipe->is_string() || recipe->get<std::string>().empty())
    return {error_response(req, 400, "recipe must be given: the name of a recipe file")};
  std::string error;
  RunCoordinator::StartRequest r;
  r.recipe = recipe->get<std::string>();
  r.serial = text_field(body, "serial", kMaxTextField, error);
  if (r.serial && r.serial->empty())
    error = "serial must not be empty (leave it out to use the sensor's)";
  r.operator_name = text_field(body, "operator", kMaxTextField, error).value_or("");
  if (!error.empty()) return {error_response(req, 400, error)};
  if (shutting_down) return {error_response(req, 503, "the station is shutting down")};

  auto keep_alive = req.keep_alive();
  auto version = req.version();
  auto now = station_.start_run(r, [session, keep_alive, version](Reply reply) {
    Request shape;
    shape.version(version);
    shape.keep_alive(keep_alive);
    auto res = json_response(shape, reply.status, reply.body);
    if (reply.status == 201 && reply.body.contains("id"))
      res.set(http::field::location,
              "/api/runs/" + std::to_string(reply.body["id"].get<int64_t>()));
    session->send_later(std::move(res));
  });
  if (now) return {json_response(req, now->status, now->body)};
  return {std::nullopt, true};
}

Response Api::run(const Request& req, int64_t id) {
  const auto detail = run_detail(store_, id);
  if (!detail) return error_response(req, 404, fmt::format("run {}: no such run", id));
  return json_response(req, 200, *detail);
}

Response Api::report(const Request& req, int64_t id, const std::string& format) {
  if (!report::find_format(format))
    return error_response(req, 404,
                          "no report format '" + format + "' (" + report::format_names() + ")");
  if (!store_.run(id)) return error_response(req, 404, fmt::format("run {}: no such run", id));
  const auto r = render_report(store_, id, format);
  if (!r)
    return error_response(req, 404,
                          fmt::format("run {} has no report: it has no fit (status {})", id,
                                      common::to_string(store_.run(id)->status)));
  auto res = make_response(req, http::status::ok, r->content_type, r->body);
  // A report shows what operators typed: whatever it holds, it runs nothing.
  res.set("Content-Security-Policy",
          "default-src 'none'; style-src 'unsafe-inline'; img-src data:; frame-ancestors 'none'");
  if (format != "html")
    res.set(http::field::content_disposition, fmt::format("inline; filename=\"{}\"", r->file_name));
  return res;
}

Response Api::abort(const Request& req, int64_t id, const json& body) {
  if (const auto e = unknown_key(body, {"operator"}); !e.empty())
    return error_response(req, 400, e);
  std::string error;
  const std::string who = text_field(body, "operator", kMaxTextField, error).value_or("");
  if (!error.empty()) return error_response(req, 400, error);
  if (const auto reply = station_.abort_run(id, who))
    return json_response(req, reply->status, reply->body);
  const auto r = store_.run(id);
  if (!r) return error_response(req, 404, fmt::format("run {}: no such run", id));
  return error_response(req, 409,
                        r->status == common::RunStatus::running
                            ? fmt::format("run {} is run by another process, not this station", id)
                            : fmt::format("run {} is {}: only a running run can be aborted", id,
                                          common::to_string(r->status)));
}

Response Api::prompt(const Request& req, const json& body) {
  if (const auto e = unknown_key(body, {"answer", "operator"}); !e.empty())
    return error_response(req, 400, e);
  const auto answer = body.find("answer");
  if (answer == body.end() || !answer->is_string())
    return error_response(req, 400, "answer must be given, as a string");
  std::string error;
  const std::string text = text_field(body, "answer", kMaxAnswer, error).value_or("");
  const std::string who = text_field(body, "operator", kMaxTextField, error).value_or("");
  if (!error.empty()) return error_response(req, 400, error);
  const Reply reply = station_.answer_prompt(text, who);
  return json_response(req, reply.status, reply.body);
}

// --- sessions ---

void Session::read_request() {
  parser_.emplace();
  parser_->body_limit(kMaxBody);
  parser_->header_limit(kMaxHeader);
  stream_.expires_after(kRequestTimeout);
  http::async_read(
      stream_, buffer_, *parser_,
      [self = shared_from_this()](beast::error_code ec, std::size_t) { self->on_read(ec); });
}

void Session::on_read(beast::error_code ec) {
  if (ec == http::error::end_of_stream || ec == beast::error::timeout ||
      ec == asio::error::connection_reset || ec == asio::error::operation_aborted)
    return close();
  if (ec) {
    // Malformed or oversized: answered, then the connection closes (its rest cannot be read
    // as a request).
    Request shape;
    shape.version(11);
    shape.keep_alive(false);
    const bool too_big = ec == http::error::body_limit || ec == http::error::header_limit;
    auto res = error_response(shape, too_big ? 413 : 400,
                              too_big ? "request too large" : "malformed request: " + ec.message());
    return send(std::move(res));
  }
  const Request req = parser_->release();
  auto outcome = api_.handle(req, shared_from_this());
  if (outcome.events) return start_events();
  if (outcome.deferred) return;  // send_later() follows
  send(std::move(*outcome.now));
}

void Session::send(Response res) {
  response_ = std::make_shared<Response>(std::move(res));
  stream_.expires_after(kRequestTimeout);
  http::async_write(stream_, *response_,
                    [self = shared_from_this()](beast::error_code ec, std::size_t) {
                      if (ec || !self->response_->keep_alive()) return self->close();
                      self->response_.reset();
                      self->read_request();
                    });
}

void Session::close() {
  if (closed_) return;
  closed_ = true;
  if (client_) api_.hub().unsubscribe(client_);
  client_.reset();
  if (keep_alive_timer_) keep_alive_timer_->cancel();
  if (stall_timer_) stall_timer_->cancel();
  beast::error_code ec;
  stream_.socket().shutdown(tcp::socket::shutdown_both, ec);
  stream_.socket().close(ec);
}

void Session::start_events() {
  stream_.expires_never();
  keep_alive_timer_.emplace(stream_.get_executor());
  stall_timer_.emplace(stream_.get_executor());
  std::weak_ptr<Session> weak = weak_from_this();
  client_ = api_.hub().subscribe([weak] {
    if (auto self = weak.lock()) self->wake();
  });
  // The page's first event is the whole state; every later one is a change to it.
  json first = api_.station().status();
  first["station"]["token"] = api_.security().token.has_value();
  pending_ =
      "HTTP/1.1 200 OK\r\nContent-Type: text/event-stream; charset=utf-8\r\n"
      "Cache-Control: no-store\r\nX-Content-Type-Options: nosniff\r\nConnection: close\r\n"
      "X-Accel-Buffering: no\r\n\r\nretry: 2000\n\n" +
      EventHub::format("status", first);
  drain();
  keep_alive();
  watch_disconnect();
}

void Session::wake() {
  // Called from the run's thread or the monitor's: only schedules the drain on ours.
  if (drain_posted_.exchange(true)) return;
  asio::post(stream_.get_executor(), [self = shared_from_this()] {
    self->drain_posted_ = false;
    self->drain();
  });
}

void Session::drain() {
  if (closed_ || writing_) return;
  if (client_) {
    if (client_->overflowed()) return close();  // it will reconnect and read the state anew
    pending_ += client_->take();
  }
  if (pending_.empty()) return;
  out_ = std::make_shared<std::string>(std::move(pending_));
  pending_.clear();
  writing_ = true;
  stall_timer_->expires_after(kStalledWrite);
  stall_timer_->async_wait([weak = weak_from_this()](beast::error_code ec) {
    if (ec) return;
    if (auto self = weak.lock()) self->close();
  });
  asio::async_write(stream_.socket(), asio::buffer(*out_),
                    [self = shared_from_this()](beast::error_code ec, std::size_t) {
                      self->writing_ = false;
                      self->stall_timer_->cancel();
                      if (ec) return self->close();
                      self->drain();
                    });
}

void Session::keep_alive() {
  keep_alive_timer_->expires_after(kKeepAlive);
  keep_alive_timer_->async_wait([self = shared_from_this()](beast::error_code ec) {
    if (ec || self->closed_) return;
    self->pending_ += ": keep-alive\n\n";
    self->drain();
    self->keep_alive();
  });
}

void Session::watch_disconnect() {
  // A page sends nothing on its live feed: a read that ends is the page gone.
  stream_.socket().async_read_some(asio::buffer(sink_),
                                   [self = shared_from_this()](beast::error_code ec, std::size_t) {
                                     if (ec) return self->close();
                                     self->watch_disconnect();
                                   });
}

class Listener : public std::enable_shared_from_this<Listener> {
 public:
  Listener(asio::io_context& io, Api& api) : acceptor_(io), api_(api) {}

  void listen(const tcp::endpoint& endpoint) {
    acceptor_.open(endpoint.protocol());
    acceptor_.set_option(asio::socket_base::reuse_address(true));
    acceptor_.bind(endpoint);
    acceptor_.listen(asio::socket_base::max_listen_connections);
  }
  tcp::endpoint local_endpoint() const { return acceptor_.local_endpoint(); }
  void accept() {
    // One I/O thread: every connection runs on it, so none needs a strand.
    acceptor_.async_accept([self = shared_from_this()](beast::error_code ec, tcp::socket socket) {
      if (ec == asio::error::operation_aborted) return;
      if (!ec) std::make_shared<Session>(std::move(socket), self->api_)->start();
      self->accept();
    });
  }
  void stop() {
    beast::error_code ec;
    acceptor_.close(ec);
  }

 private:
  tcp::acceptor acceptor_;
  Api& api_;
};

// Every name and address this station answers to: what --listen named, the address it is
// bound to, and for loopback or every-interface addresses the machine's own names and
// addresses.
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

}  // namespace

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

int serve(const ServeOptions& o, const std::function<void(const std::string& url)>& ready) {
  common::HostPort listen;
  try {
    listen = common::parse_host_port(o.listen, "--listen");
  } catch (const common::UriError& e) {
    throw common::InputError(e.what());
  }
  std::error_code fs_ec;
  if (!std::filesystem::is_directory(o.recipes_dir, fs_ec))
    throw common::InputError("--recipes " + o.recipes_dir + ": no such folder");
  app::InstrumentOptions instruments;
  instruments.sim_speed = o.sim_speed;
  app::check_instrument_settings(o.config, instruments);

  asio::io_context resolve_io;
  tcp::resolver resolver(resolve_io);
  beast::error_code ec;
  const auto found = resolver.resolve(listen.host, std::to_string(listen.port), ec);
  if (ec || found.empty())
    throw common::InputError("--listen " + o.listen + ": cannot resolve '" + listen.host +
                             "': " + ec.message());
  const tcp::endpoint endpoint = found.begin()->endpoint();
  if (!endpoint.address().is_loopback() && !o.token)
    throw common::InputError(
        "--listen " + o.listen +
        " is not a loopback address: anyone who can reach it could run "
        "the bench, so give --token-file FILE (every request must then carry the token)");

  // Declared before the I/O context, so they outlive the connections it destroys.
  EventHub hub;
  const auto store = app::open_store_reader(
      o.db_path, [](const std::string& line) { std::cerr << "bench serve: " << line << "\n"; });
  CoordinatorOptions so;
  so.config = o.config;
  so.db_path = o.db_path;
  so.recipes_dir = o.recipes_dir;
  so.report_dir = o.report_dir;
  so.sim_speed = o.sim_speed;
  so.seed = o.seed;
  RunCoordinator station(so, hub);

  asio::io_context io(1);
  Security security;
  security.token = o.token;
  Api api(station, hub, *store, security);
  auto listener = std::make_shared<Listener>(io, api);
  try {
    listener->listen(endpoint);
  } catch (const boost::system::system_error& e) {
    throw common::InputError("--listen " + o.listen + ": cannot listen: " + e.code().message());
  }
  const tcp::endpoint bound = listener->local_endpoint();
  api.security().port = bound.port();
  api.security().hosts = own_hosts(listen.host, bound);

  // A closed page's socket must not end the process mid-run.
  std::signal(SIGPIPE, SIG_IGN);
  asio::signal_set signals(io, SIGINT, SIGTERM, SIGHUP);
  int exit_code = 0;
  int signals_seen = 0;
  std::function<void()> wait_for_signal = [&] {
    signals.async_wait([&](beast::error_code sig_ec, int) {
      if (sig_ec) return;
      if (++signals_seen == 1) {
        // As `bench run` does: the run stops safely first, then the station ends.
        api.shutting_down = true;
        listener->stop();
        station.shutdown([&io, &exit_code](bool stopped_a_run) {
          asio::post(io, [&io, &exit_code, stopped_a_run] {
            exit_code = stopped_a_run ? 3 : 0;
            io.stop();
          });
        });
      } else {
        static const char msg[] = "bench serve: stopping safely (field to zero, output off)...\n";
        [[maybe_unused]] auto n = write(2, msg, sizeof msg - 1);
      }
      wait_for_signal();
    });
  };
  wait_for_signal();
  listener->accept();
  station.start();

  const auto a = bound.address();
  const std::string shown_host = a.is_v6() ? "[" + a.to_string() + "]" : a.to_string();
  ready("http://" + shown_host + ":" + std::to_string(bound.port()) + "/");
  io.run();
  // The run thread may still be finishing (its last event, the reply it owes): it ends before
  // the connections it would reach are destroyed with the I/O context.
  station.join();
  return exit_code;
}

}  // namespace hb::server
