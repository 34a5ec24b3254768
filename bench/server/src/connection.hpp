#pragma once
// The station's connections, all on one Asio thread: a Session reads requests one after
// another and answers each (the router says how), or turns into a page's live feed; the
// Listener accepts them. A connection that is slow, stalled or gone costs only itself.
#include <array>
#include <atomic>
#include <boost/asio/ip/tcp.hpp>
#include <boost/asio/post.hpp>
#include <boost/asio/steady_timer.hpp>
#include <boost/beast/core.hpp>
#include <boost/beast/http.hpp>
#include <chrono>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "event_hub.hpp"
#include "http_message.hpp"
#include "router.hpp"

namespace hb::server {

namespace asio = boost::asio;
namespace beast = boost::beast;
using tcp = asio::ip::tcp;

class Session;

// The station's open connections, so that it never holds more than its descriptors allow:
// at the cap the one idle the longest (a kept-alive connection waiting for its next request)
// is closed for the new one. Shared by the listener and every session, which outlive each
// other in no fixed order.
class Connections {
 public:
  explicit Connections(std::size_t cap) : cap_(cap) {}
  std::size_t cap() const { return cap_; }
  std::size_t size() const { return open_.size(); }
  void add(const std::shared_ptr<Session>& s) { open_.push_back(s); }
  void remove(const Session* s);
  // Closes the connection idle the longest; false when none is idle.
  bool shed_oldest_idle();

 private:
  std::size_t cap_;
  std::vector<std::weak_ptr<Session>> open_;
};

// How many connections a station with this process's descriptor limit may hold: the rest
// are kept for its database, reports, instruments and the accept itself.
std::size_t connection_cap();

class Session : public std::enable_shared_from_this<Session> {
 public:
  Session(tcp::socket socket, Router& router, std::shared_ptr<Connections> connections)
      : stream_(std::move(socket)), router_(router), connections_(std::move(connections)) {}
  ~Session();
  void start() { read_request(); }
  // Waiting for a request of which nothing has come yet, since `idle_since()`.
  bool idle() const {
    return idle_ && !closed_ && buffer_.size() == 0 && parser_ && !parser_->got_some();
  }
  std::chrono::steady_clock::time_point idle_since() const { return idle_since_; }
  void close();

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
  void wake();
  void drain();
  void keep_alive();
  void watch_disconnect();

  beast::tcp_stream stream_;
  Router& router_;
  std::shared_ptr<Connections> connections_;
  bool idle_ = false;
  std::chrono::steady_clock::time_point idle_since_{};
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

class Listener : public std::enable_shared_from_this<Listener> {
 public:
  Listener(asio::io_context& io, Router& router, std::size_t cap = connection_cap())
      : acceptor_(io),
        retry_(io),
        router_(router),
        connections_(std::make_shared<Connections>(cap)) {}

  void listen(const tcp::endpoint& endpoint) {
    acceptor_.open(endpoint.protocol());
    acceptor_.set_option(asio::socket_base::reuse_address(true));
    acceptor_.bind(endpoint);
    acceptor_.listen(asio::socket_base::max_listen_connections);
  }
  tcp::endpoint local_endpoint() const { return acceptor_.local_endpoint(); }
  void accept();
  void stop() {
    beast::error_code ec;
    acceptor_.close(ec);
    retry_.cancel();
  }

 private:
  void on_accept(beast::error_code ec, tcp::socket socket);

  tcp::acceptor acceptor_;
  asio::steady_timer retry_;
  std::chrono::milliseconds backoff_{0};
  Router& router_;
  std::shared_ptr<Connections> connections_;
};

}  // namespace hb::server
