// The only translation unit of the SCPI driver that includes Boost.Asio (it compiles slowly).
#include "hb/scpi/session.hpp"

#include <termios.h>

#include <atomic>
#include <boost/asio/connect.hpp>
#include <boost/asio/io_context.hpp>
#include <boost/asio/ip/tcp.hpp>
#include <boost/asio/read_until.hpp>
#include <boost/asio/serial_port.hpp>
#include <boost/asio/write.hpp>
#include <mutex>

namespace hb::scpi {

namespace asio = boost::asio;
using boost::system::error_code;

namespace {

// A device's error queue is at least this long (IEEE 488.2 asks for a queue, SCPI for at
// least 2 entries); draining stops here so a device that never says "0" cannot hang us.
constexpr int kMaxDrain = 16;

// Why an attempt failed, for the one transient error at the end.
struct LinkFailure {
  std::string what;
};

}  // namespace

struct Session::Impl {
  Endpoint endpoint;
  SessionOptions options;
  std::string instrument;
  mutable std::mutex mutex;  // guards everything below
  asio::io_context io;
  asio::ip::tcp::socket socket{io};
  asio::serial_port port{io};
  bool connected = false;
  std::string rx;  // bytes after the last line read
  std::atomic<std::uint64_t> generation{0};
  std::atomic<std::uint64_t> exchanges{0}, connects{0}, transient_failures{0}, retries{0};

  // Runs one asynchronous operation to completion or until `timeout`; a late one is
  // cancelled and its handler run, so nothing outlives this call.
  template <class Start>
  error_code run(std::chrono::milliseconds timeout, Start start) {
    bool done = false;
    error_code result;
    start([&](const error_code& ec, auto&&...) {
      result = ec;
      done = true;
    });
    io.restart();
    io.run_for(timeout);
    if (done) return result;
    if (socket.is_open()) socket.cancel();
    if (port.is_open()) port.cancel();
    io.restart();
    io.run();
    return asio::error::timed_out;
  }

  void close_link() {
    error_code ignored;
    if (socket.is_open()) socket.close(ignored);
    if (port.is_open()) port.close(ignored);
    rx.clear();
    connected = false;
  }

  void connect() {
    if (const auto* tcp = std::get_if<TcpEndpoint>(&endpoint)) {
      asio::ip::tcp::resolver resolver(io);
      error_code ec;
      const auto addresses = resolver.resolve(tcp->host, std::to_string(tcp->port), ec);
      if (ec) throw LinkFailure{"connect: resolve " + tcp->host + ": " + ec.message()};
      ec = run(options.timeout, [&](auto handler) {
        asio::async_connect(socket, addresses,
                            [handler](const error_code& e, const auto&) mutable { handler(e); });
      });
      if (ec) {
        close_link();
        throw LinkFailure{"connect: " + ec.message()};
      }
      socket.set_option(asio::ip::tcp::no_delay(true), ec);
    } else {
      const auto& serial = std::get<SerialEndpoint>(endpoint);
      error_code ec;
      port.open(serial.device, ec);
      if (!ec)
        port.set_option(asio::serial_port::baud_rate(static_cast<unsigned>(serial.baud)), ec);
      if (!ec) port.set_option(asio::serial_port::character_size(8), ec);
      if (!ec) port.set_option(asio::serial_port::parity(asio::serial_port::parity::none), ec);
      if (!ec) port.set_option(asio::serial_port::stop_bits(asio::serial_port::stop_bits::one), ec);
      if (!ec)
        port.set_option(asio::serial_port::flow_control(asio::serial_port::flow_control::none), ec);
      if (ec) {
        close_link();
        throw LinkFailure{"open " + serial.device + ": " + ec.message()};
      }
      // Whatever the line holds from before belongs to nobody.
      ::tcflush(port.native_handle(), TCIFLUSH);
    }
    connected = true;
    ++connects;
    ++generation;
    // A fresh start: errors queued before this connection are not ours.
    write_line("*CLS");
  }

  template <class Stream>
  error_code write_to(Stream& s, const std::string& data) {
    return run(options.timeout, [&](auto handler) {
      asio::async_write(s, asio::buffer(data),
                        [handler](const error_code& e, std::size_t) mutable { handler(e); });
    });
  }

  void write_line(const std::string& text) {
    const std::string data = text + kTerminator;
    const error_code ec = socket.is_open() ? write_to(socket, data) : write_to(port, data);
    if (ec) throw LinkFailure{"write '" + text + "': " + ec.message()};
  }

  template <class Stream>
  error_code read_from(Stream& s, std::chrono::milliseconds timeout, std::size_t& n) {
    return run(timeout, [&](auto handler) {
      asio::async_read_until(s, asio::dynamic_buffer(rx, kMaxLine), kTerminator,
                             [handler, &n](const error_code& e, std::size_t got) mutable {
                               n = got;
                               handler(e);
                             });
    });
  }

  // One reply line; `after` names what it answers, for errors.
  std::string read_line(const std::string& after, std::chrono::milliseconds timeout) {
    std::size_t n = 0;
    const error_code ec =
        socket.is_open() ? read_from(socket, timeout, n) : read_from(port, timeout, n);
    if (ec == asio::error::timed_out)
      throw LinkFailure{"no reply to '" + after + "' within " + std::to_string(timeout.count()) +
                        " ms"};
    if (ec == asio::error::not_found)
      throw LinkFailure{"reply to '" + after + "' longer than " + std::to_string(kMaxLine) +
                        " bytes"};
    if (ec) throw LinkFailure{"reading the reply to '" + after + "': " + ec.message()};
    std::string line = rx.substr(0, n - 1);
    rx.erase(0, n);
    while (!line.empty() && (line.back() == '\r' || line.back() == ' ')) line.pop_back();
    return line;
  }

  // SYST:ERR? until "0": the first entry, or nullopt when the queue was empty.
  std::optional<ErrorEntry> drain_errors(const std::string& after,
                                         std::chrono::milliseconds timeout) {
    std::optional<ErrorEntry> first;
    for (int i = 0; i < kMaxDrain; ++i) {
      write_line("SYST:ERR?");
      const std::string reply = read_line("SYST:ERR?", timeout);
      const auto entry = parse_error_entry(reply);
      if (!entry)
        throw LinkFailure{"'" + reply + "' is not an error queue entry (after '" + after + "')"};
      if (!entry->is_error()) break;
      if (!first) first = entry;
    }
    return first;
  }

  ScpiError device_refused(const std::string& operation, const std::string& text,
                           const ErrorEntry& e) const {
    return ScpiError(instrument, operation,
                     "'" + text + "' refused by the device: " + format_error_entry(e), false, e);
  }

  // Runs `exchange()` with the bounded reconnect policy of the header.
  template <class Exchange>
  auto transact(const std::string& operation, Exchange exchange) {
    std::lock_guard lock(mutex);
    std::string last;
    const int attempts = 1 + std::max(0, options.max_retries);
    for (int attempt = 0; attempt < attempts; ++attempt) {
      if (attempt > 0) ++retries;
      try {
        if (!connected) connect();
        auto result = exchange();
        ++exchanges;
        return result;
      } catch (const LinkFailure& f) {
        last = f.what;
        ++transient_failures;
        close_link();
      }
    }
    throw ScpiError(
        instrument, operation,
        last + " (" + std::to_string(attempts) + (attempts == 1 ? " attempt)" : " attempts)"),
        true);
  }
};

Session::Session(Endpoint endpoint, SessionOptions options, std::string instrument)
    : impl_(std::make_unique<Impl>()) {
  impl_->endpoint = std::move(endpoint);
  impl_->options = options;
  impl_->instrument = instrument + " " + to_uri(impl_->endpoint);
}

Session::~Session() { impl_->close_link(); }

void Session::command(const std::string& operation, const std::string& text) {
  impl_->transact(operation, [&] {
    impl_->write_line(text);
    if (impl_->options.check_errors) {
      if (const auto e = impl_->drain_errors(text, impl_->options.timeout))
        throw impl_->device_refused(operation, text, *e);
    }
    return 0;
  });
}

std::string Session::query(const std::string& operation, const std::string& text) {
  return impl_->transact(operation, [&] {
    impl_->write_line(text);
    try {
      return impl_->read_line(text, impl_->options.timeout);
    } catch (const LinkFailure&) {
      // A query the device did not understand gets no reply at all; its error queue says so,
      // and that is the device's answer rather than a link failure.
      if (!impl_->options.check_errors) throw;
      std::optional<ErrorEntry> e;
      try {
        e = impl_->drain_errors(text, impl_->options.timeout);
      } catch (const LinkFailure&) {
      }
      if (e) throw impl_->device_refused(operation, text, *e);
      throw;
    }
  });
}

double Session::query_number(const std::string& operation, const std::string& text) {
  const std::string reply = query(operation, text);
  const auto v = parse_number(reply);
  if (!v) {
    // Out of step with the device: the next reply may be this one's. Start afresh.
    close();
    throw ScpiError(impl_->instrument, operation,
                    "reply '" + reply + "' to '" + text + "' is not a number", true);
  }
  return *v;
}

Idn Session::identify() {
  const std::string reply = query("identify", "*IDN?");
  const auto idn = parse_idn(reply);
  if (!idn)
    throw ScpiError(impl_->instrument, "identify",
                    "'" + reply + "' is not an *IDN? reply (maker,model,serial,firmware)", false);
  return *idn;
}

void Session::reset() {
  command("reset", "*RST");
  command("reset", "*CLS");
}

std::uint64_t Session::generation() const { return impl_->generation.load(); }

SessionCounters Session::counters() const {
  return {impl_->exchanges.load(), impl_->connects.load(), impl_->transient_failures.load(),
          impl_->retries.load()};
}

const std::string& Session::instrument() const { return impl_->instrument; }

void Session::close() {
  std::lock_guard lock(impl_->mutex);
  impl_->close_link();
}

}  // namespace hb::scpi
