#include "connection.hpp"

#include <sys/resource.h>

#include <algorithm>
#include <boost/asio/write.hpp>
#include <chrono>

#include <nlohmann/json.hpp>

namespace hb::server {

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

// The descriptors kept for everything but connections: the database and its journal, the
// instruments, report fonts and files, the pipes of the run; and an accept that fails for
// want of one waits this long at first, up to kMaxBackoff, instead of being retried at once
// (the pending connection stays in the backlog, so an immediate retry fails again, at once).
constexpr std::size_t kReservedDescriptors = 32;
constexpr std::size_t kMaxConnections = 4096;
constexpr auto kFirstBackoff = std::chrono::milliseconds(10);
constexpr auto kMaxBackoff = std::chrono::milliseconds(500);

}  // namespace

std::size_t connection_cap() {
  rlimit limit{};
  if (getrlimit(RLIMIT_NOFILE, &limit) != 0 || limit.rlim_cur == RLIM_INFINITY)
    return kMaxConnections;
  const auto n = static_cast<std::size_t>(limit.rlim_cur);
  const std::size_t reserved = std::max(kReservedDescriptors, n / 8);
  return std::clamp<std::size_t>(n > reserved ? n - reserved : 0, 4, kMaxConnections);
}

void Connections::remove(const Session* s) {
  std::erase_if(open_, [s](const std::weak_ptr<Session>& w) {
    const auto p = w.lock();
    return !p || p.get() == s;
  });
}

bool Connections::shed_oldest_idle() {
  std::shared_ptr<Session> oldest;
  for (const auto& w : open_) {
    const auto p = w.lock();
    if (p && p->idle() && (!oldest || p->idle_since() < oldest->idle_since())) oldest = p;
  }
  if (!oldest) return false;
  oldest->close();
  return true;
}

void Listener::accept() {
  // One I/O thread: every connection runs on it, so none needs a strand.
  acceptor_.async_accept([self = shared_from_this()](beast::error_code ec, tcp::socket socket) {
    self->on_accept(ec, std::move(socket));
  });
}

void Listener::on_accept(beast::error_code ec, tcp::socket socket) {
  if (ec == asio::error::operation_aborted || !acceptor_.is_open()) return;
  if (ec) {
    // Out of descriptors (EMFILE, ENFILE) or another passing failure: an idle connection
    // makes room, and the next try waits a little longer each time.
    connections_->shed_oldest_idle();
    backoff_ = std::min<std::chrono::milliseconds>(
        kMaxBackoff, backoff_.count() == 0 ? kFirstBackoff : backoff_ * 2);
    retry_.expires_after(backoff_);
    retry_.async_wait([self = shared_from_this()](beast::error_code wait_ec) {
      if (!wait_ec) self->accept();
    });
    return;
  }
  backoff_ = std::chrono::milliseconds(0);
  if (connections_->size() >= connections_->cap() && !connections_->shed_oldest_idle()) {
    // Every connection is busy or a page's live feed: the new one goes, not a working one.
    beast::error_code close_ec;
    socket.close(close_ec);
  } else {
    auto session = std::make_shared<Session>(std::move(socket), router_, connections_);
    connections_->add(session);
    session->start();
  }
  accept();
}

Session::~Session() { connections_->remove(this); }

void Session::read_request() {
  idle_ = true;
  idle_since_ = std::chrono::steady_clock::now();
  parser_.emplace();
  parser_->body_limit(kMaxBody);
  parser_->header_limit(kMaxHeader);
  stream_.expires_after(kRequestTimeout);
  http::async_read(
      stream_, buffer_, *parser_,
      [self = shared_from_this()](beast::error_code ec, std::size_t) { self->on_read(ec); });
}

void Session::on_read(beast::error_code ec) {
  idle_ = false;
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
  // Beast reads only chunked bodies; any other transfer coding would leave the body to be
  // read as the next request, so it is refused and the connection closed (RFC 9112 6.1).
  if (const auto te = parser_->get().find(http::field::transfer_encoding);
      te != parser_->get().end() && (parser_->get().count(http::field::transfer_encoding) > 1 ||
                                     lower(trim(std::string(te->value()))) != "chunked")) {
    Request shape;
    shape.version(11);
    shape.keep_alive(false);
    return send(error_response(
        shape, 400,
        "unsupported Transfer-Encoding '" + std::string(te->value()) + "' (only chunked is read)"));
  }
  const Request req = parser_->release();
  auto outcome = router_.handle(req, shared_from_this());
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
  if (client_) router_.hub().unsubscribe(client_);
  client_.reset();
  if (keep_alive_timer_) keep_alive_timer_->cancel();
  if (stall_timer_) stall_timer_->cancel();
  beast::error_code ec;
  stream_.socket().shutdown(tcp::socket::shutdown_both, ec);
  stream_.socket().close(ec);
  connections_->remove(this);
}

void Session::start_events() {
  stream_.expires_never();
  keep_alive_timer_.emplace(stream_.get_executor());
  stall_timer_.emplace(stream_.get_executor());
  std::weak_ptr<Session> weak = weak_from_this();
  client_ = router_.hub().subscribe([weak] {
    if (auto self = weak.lock()) self->wake();
  });
  // The page's first event is the whole state; every later one is a change to it.
  json first = router_.station().status();
  first["station"]["token"] = router_.security().token.has_value();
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

}  // namespace hb::server
