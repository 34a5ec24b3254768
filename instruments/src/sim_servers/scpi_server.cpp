// The SCPI servers of the simulated cage. The only translation unit of the simulators that
// includes Boost.Asio for SCPI.
#include "hb/sim/scpi_server.hpp"

#include <boost/asio/io_context.hpp>
#include <boost/asio/ip/tcp.hpp>
#include <boost/asio/post.hpp>
#include <boost/asio/read_until.hpp>
#include <boost/asio/write.hpp>
#include <deque>
#include <future>
#include <list>
#include <mutex>
#include <optional>
#include <thread>

#include "hb/scpi/protocol.hpp"

namespace hb::sim {

namespace asio = boost::asio;
using asio::ip::tcp;
using boost::system::error_code;

namespace {

// SCPI-99 error codes (volume 2, chapter 21) the simulators raise.
constexpr int kDataTypeError = -104;
constexpr int kParameterNotAllowed = -108;
constexpr int kMissingParameter = -109;
constexpr int kUndefinedHeader = -113;
constexpr int kIllegalParameterValue = -224;
constexpr int kDataOutOfRange = -222;
constexpr int kQueueOverflow = -350;
constexpr std::size_t kQueueLength = 16;

// What a command raises into the error queue instead of being carried out.
struct CommandError {
  int code;
  std::string message;
};

double number_arg(const scpi::Command& c) {
  if (c.args.empty()) throw CommandError{kMissingParameter, "Missing parameter"};
  if (c.args.size() > 1) throw CommandError{kParameterNotAllowed, "Parameter not allowed"};
  const auto v = scpi::parse_number(c.args[0]);
  if (!v) throw CommandError{kDataTypeError, "Data type error"};
  return *v;
}

void no_args(const scpi::Command& c) {
  if (!c.args.empty()) throw CommandError{kParameterNotAllowed, "Parameter not allowed"};
}

}  // namespace

struct ScpiServer::Device {
  virtual ~Device() = default;
  virtual scpi::Idn idn() const = 0;
  virtual void reset() = 0;
  // The reply of a query, nullopt for a command; CommandError when refused.
  virtual std::optional<std::string> handle(const scpi::Command& c) = 0;
};

namespace {

class SupplyDevice final : public ScpiServer::Device {
 public:
  explicit SupplyDevice(BipolarSupplyModel& m) : m_(m) {}
  scpi::Idn idn() const override {
    const auto& id = m_.identity();
    return {id.maker, id.model, id.serial, id.firmware};
  }
  void reset() override { m_.reset(); }
  std::optional<std::string> handle(const scpi::Command& c) override {
    using scpi::header_matches;
    if (header_matches(c.header, "OUTPut[:STATe]")) {
      if (c.query) {
        no_args(c);
        return m_.output() ? "1" : "0";
      }
      if (c.args.size() != 1) throw CommandError{kMissingParameter, "Missing parameter"};
      const auto on = scpi::parse_bool(c.args[0]);
      if (!on) throw CommandError{kIllegalParameterValue, "Illegal parameter value"};
      m_.set_output(*on);
      return std::nullopt;
    }
    if (header_matches(c.header, "[SOURce:]CURRent[:LEVel][:IMMediate][:AMPLitude]")) {
      if (c.query) {
        no_args(c);
        return scpi::format_number(m_.current_setpoint_A());
      }
      try {
        m_.set_current_setpoint_A(number_arg(c));
      } catch (const DeviceRefusal&) {
        throw CommandError{kDataOutOfRange, "Data out of range"};
      }
      return std::nullopt;
    }
    if (header_matches(c.header, "[SOURce:]VOLTage[:LEVel][:IMMediate][:AMPLitude]")) {
      if (c.query) {
        no_args(c);
        return scpi::format_number(m_.compliance_V());
      }
      try {
        m_.set_compliance_V(number_arg(c));
      } catch (const DeviceRefusal&) {
        throw CommandError{kDataOutOfRange, "Data out of range"};
      }
      return std::nullopt;
    }
    if (c.query && header_matches(c.header, "MEASure[:SCALar]:CURRent[:DC]")) {
      no_args(c);
      return scpi::format_number(m_.measured_current_A());
    }
    if (c.query && header_matches(c.header, "MEASure[:SCALar]:VOLTage[:DC]")) {
      no_args(c);
      return scpi::format_number(m_.measured_voltage_V());
    }
    throw CommandError{kUndefinedHeader, "Undefined header"};
  }

 private:
  BipolarSupplyModel& m_;
};

class ReferenceDevice final : public ScpiServer::Device {
 public:
  explicit ReferenceDevice(SimCage& cage) : cage_(cage) {}
  scpi::Idn idn() const override {
    return {kSimReferenceMaker, kSimReferenceModel, cage_.reference().serial, "1.0"};
  }
  void reset() override { gauss_ = false; }
  std::optional<std::string> handle(const scpi::Command& c) override {
    using scpi::header_matches;
    if (header_matches(c.header, "UNIT[:FIELD]")) {
      if (c.query) {
        no_args(c);
        return gauss_ ? "G" : "T";
      }
      if (c.args.size() != 1) throw CommandError{kMissingParameter, "Missing parameter"};
      const std::string& u = c.args[0];
      if (u == "T" || u == "t" || u == "TESLA" || u == "tesla") {
        gauss_ = false;
      } else if (u == "G" || u == "g" || u == "GAUSS" || u == "gauss") {
        gauss_ = true;
      } else {
        throw CommandError{kIllegalParameterValue, "Illegal parameter value"};
      }
      return std::nullopt;
    }
    if (c.query && (header_matches(c.header, "FETCh[:FIELD][:DC]") ||
                    header_matches(c.header, "MEASure[:FIELD][:DC]"))) {
      if (c.args.size() > 1) throw CommandError{kParameterNotAllowed, "Parameter not allowed"};
      const std::string which = c.args.empty() ? "ALL" : c.args[0];
      const Vec3 b = cage_.reference_reading_nT();
      // nT to the unit: 1 T = 1e9 nT, 1 G = 1e5 nT.
      const double per_unit = gauss_ ? 1e5 : 1e9;
      const auto text = [&](std::size_t i) { return scpi::format_number(b[i] / per_unit); };
      if (which == "ALL" || which == "all") return text(0) + "," + text(1) + "," + text(2);
      if (which == "X" || which == "x") return text(0);
      if (which == "Y" || which == "y") return text(1);
      if (which == "Z" || which == "z") return text(2);
      throw CommandError{kIllegalParameterValue, "Illegal parameter value"};
    }
    throw CommandError{kUndefinedHeader, "Undefined header"};
  }

 private:
  SimCage& cage_;
  bool gauss_ = false;
};

}  // namespace

struct ScpiServer::Impl {
  std::unique_ptr<Device> device;
  std::string host;
  std::uint16_t requested_port = 0;
  std::uint16_t bound_port = 0;
  asio::io_context io;
  std::optional<tcp::acceptor> acceptor;
  std::thread thread;
  std::mutex mutex;  // guards errors (the io thread is the only other user)
  std::deque<scpi::ErrorEntry> errors;

  struct Client {
    explicit Client(asio::io_context& io) : socket(io) {}
    tcp::socket socket;
    std::string rx;
    std::string tx;
  };
  std::list<std::shared_ptr<Client>> clients;

  void push_error(int code, std::string message) {
    std::lock_guard lock(mutex);
    if (errors.size() + 1 >= kQueueLength) {
      // SCPI: the last entry becomes "Queue overflow" and newer errors are lost.
      if (errors.size() < kQueueLength) errors.push_back({kQueueOverflow, "Queue overflow"});
      return;
    }
    errors.push_back({code, std::move(message)});
  }

  std::string pop_error() {
    std::lock_guard lock(mutex);
    if (errors.empty()) return scpi::format_error_entry({0, "No error"});
    const auto e = errors.front();
    errors.pop_front();
    return scpi::format_error_entry(e);
  }

  // One program message: every query's reply, joined by ';' as IEEE 488.2 says, or nothing.
  std::optional<std::string> execute(std::string_view line) {
    std::optional<std::string> replies;
    for (const scpi::Command& c : scpi::parse_program_message(line)) {
      std::optional<std::string> reply;
      try {
        reply = execute_one(c);
      } catch (const CommandError& e) {
        push_error(e.code, e.message);
        // A refused query sends no reply: the client times out and reads the queue.
      }
      if (reply) replies = replies ? *replies + ";" + *reply : *reply;
    }
    return replies;
  }

  std::optional<std::string> execute_one(const scpi::Command& c) {
    using scpi::header_matches;
    if (header_matches(c.header, "*IDN") && c.query) return scpi::format_idn(device->idn());
    if (header_matches(c.header, "*RST") && !c.query) {
      device->reset();
      return std::nullopt;
    }
    if (header_matches(c.header, "*CLS") && !c.query) {
      std::lock_guard lock(mutex);
      errors.clear();
      return std::nullopt;
    }
    if (header_matches(c.header, "*OPC") && c.query) return "1";
    if (header_matches(c.header, "SYSTem:ERRor[:NEXT]") && c.query) return pop_error();
    if (!c.header.empty() && c.header.front() == '*')
      throw CommandError{kUndefinedHeader, "Undefined header"};
    return device->handle(c);
  }

  void accept() {
    auto client = std::make_shared<Client>(io);
    acceptor->async_accept(client->socket, [this, client](const error_code& ec) {
      if (ec == asio::error::operation_aborted || !acceptor || !acceptor->is_open()) return;
      if (!ec) {
        clients.push_back(client);
        read(client);
      }
      accept();
    });
  }

  void read(const std::shared_ptr<Client>& client) {
    asio::async_read_until(client->socket, asio::dynamic_buffer(client->rx, scpi::kMaxLine),
                           scpi::kTerminator, [this, client](const error_code& ec, std::size_t n) {
                             if (ec) {
                               // A line beyond the limit is garbage: the connection is closed, as
                               // it ends any other broken exchange.
                               error_code ignored;
                               client->socket.close(ignored);
                               clients.remove(client);
                               return;
                             }
                             std::string line = client->rx.substr(0, n - 1);
                             client->rx.erase(0, n);
                             if (!line.empty() && line.back() == '\r') line.pop_back();
                             const auto reply = execute(line);
                             if (!reply) {
                               read(client);
                               return;
                             }
                             client->tx = *reply + scpi::kTerminator;
                             asio::async_write(client->socket, asio::buffer(client->tx),
                                               [this, client](const error_code& wec, std::size_t) {
                                                 if (wec) {
                                                   clients.remove(client);
                                                   return;
                                                 }
                                                 read(client);
                                               });
                           });
  }

  void close_clients() {
    for (auto& c : clients) {
      error_code ignored;
      c->socket.close(ignored);
    }
    clients.clear();
  }
};

ScpiServer::ScpiServer(std::unique_ptr<Device> device, std::string host, std::uint16_t port)
    : impl_(std::make_unique<Impl>()) {
  impl_->device = std::move(device);
  impl_->host = std::move(host);
  impl_->requested_port = port;
}

std::unique_ptr<ScpiServer> ScpiServer::supply(BipolarSupplyModel& model, std::string host,
                                               std::uint16_t port) {
  return std::unique_ptr<ScpiServer>(
      new ScpiServer(std::make_unique<SupplyDevice>(model), std::move(host), port));
}

std::unique_ptr<ScpiServer> ScpiServer::reference(SimCage& cage, std::string host,
                                                  std::uint16_t port) {
  return std::unique_ptr<ScpiServer>(
      new ScpiServer(std::make_unique<ReferenceDevice>(cage), std::move(host), port));
}

ScpiServer::~ScpiServer() { stop(); }

void ScpiServer::start() {
  if (impl_->thread.joinable()) return;
  const tcp::endpoint ep(asio::ip::make_address(impl_->host), impl_->requested_port);
  impl_->acceptor.emplace(impl_->io);
  try {
    impl_->acceptor->open(ep.protocol());
    impl_->acceptor->set_option(tcp::acceptor::reuse_address(true));
    impl_->acceptor->bind(ep);
    impl_->acceptor->listen();
  } catch (const boost::system::system_error& e) {
    impl_->acceptor.reset();
    throw std::system_error(e.code().value(), std::generic_category(),
                            "SCPI server " + impl_->host + ":" +
                                std::to_string(impl_->requested_port) + ": " + e.what());
  }
  impl_->bound_port = impl_->acceptor->local_endpoint().port();
  impl_->io.restart();
  impl_->accept();
  impl_->thread = std::thread([this] { impl_->io.run(); });
}

void ScpiServer::stop() {
  if (!impl_->thread.joinable()) return;
  asio::post(impl_->io, [this] {
    error_code ignored;
    if (impl_->acceptor) impl_->acceptor->close(ignored);
    impl_->close_clients();
  });
  impl_->thread.join();
  impl_->acceptor.reset();
}

std::uint16_t ScpiServer::port() const { return impl_->bound_port; }

std::string ScpiServer::uri() const {
  return "scpi://" + impl_->host + ":" + std::to_string(impl_->bound_port);
}

void ScpiServer::drop_connections() {
  std::promise<void> done;
  asio::post(impl_->io, [this, &done] {
    impl_->close_clients();
    done.set_value();
  });
  done.get_future().wait();
}

std::array<std::unique_ptr<ScpiServer>, 3> start_supply_servers(SimCage& cage,
                                                                const std::string& host,
                                                                std::uint16_t port) {
  constexpr int kTries = 8;
  for (int attempt = 0;; ++attempt) {
    std::array<std::unique_ptr<ScpiServer>, 3> out;
    try {
      out[0] = ScpiServer::supply(cage.supply(0), host, port);
      out[0]->start();
      const std::uint16_t base = out[0]->port();
      for (std::size_t i = 1; i < 3; ++i) {
        out[i] = ScpiServer::supply(cage.supply(i), host, static_cast<std::uint16_t>(base + i));
        out[i]->start();
      }
      return out;
    } catch (const std::system_error&) {
      // With an ephemeral first port a taken neighbour is bad luck: try another base.
      if (port != 0 || attempt + 1 >= kTries) throw;
    }
  }
}

}  // namespace hb::sim
