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
#include <memory>
#include <optional>
#include <string>

#include "event_hub.hpp"
#include "http_message.hpp"
#include "router.hpp"

namespace hb::server {

namespace asio = boost::asio;
namespace beast = boost::beast;
using tcp = asio::ip::tcp;

class Session : public std::enable_shared_from_this<Session> {
 public:
  Session(tcp::socket socket, Router& router) : stream_(std::move(socket)), router_(router) {}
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
  Router& router_;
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
  Listener(asio::io_context& io, Router& router) : acceptor_(io), router_(router) {}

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
      if (!ec) std::make_shared<Session>(std::move(socket), self->router_)->start();
      self->accept();
    });
  }
  void stop() {
    beast::error_code ec;
    acceptor_.close(ec);
  }

 private:
  tcp::acceptor acceptor_;
  Router& router_;
};

}  // namespace hb::server
