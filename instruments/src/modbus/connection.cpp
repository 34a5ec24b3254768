#include "hb/modbus/connection.hpp"

#include <modbus/modbus.h>

#include <atomic>
#include <cerrno>
#include <mutex>

namespace hb::modbus {

namespace {

// libmodbus reports an exception reply as errno MODBUS_ENOBASE + code (modbus.h).
std::optional<int> exception_code_of(int error_number) {
  if (error_number >= EMBXILFUN && error_number <= EMBXGTAR) {
    return error_number - MODBUS_ENOBASE;
  }
  return std::nullopt;
}

std::string range(const char* table, int addr, int count) {
  std::string out = std::string(table) + " " + std::to_string(addr);
  if (count > 1) out += "-" + std::to_string(addr + count - 1);
  return out;
}

}  // namespace

struct Connection::Impl {
  Endpoint endpoint;
  ConnectionOptions options;
  std::string instrument;
  mutable std::mutex mutex;  // guards ctx and connected
  modbus_t* ctx = nullptr;
  bool connected = false;
  std::atomic<std::uint64_t> generation{0};
  std::atomic<std::uint64_t> transactions{0}, connects{0}, transient_failures{0}, retries{0};

  // Runs `request(ctx)` (libmodbus convention: -1 and errno on failure) under the mutex, with
  // the bounded reconnect policy of the header.
  template <class Request>
  void transact(const std::string& operation, const std::string& what, Request request) {
    std::lock_guard lock(mutex);
    int last_errno = 0;
    std::string stage;
    const int attempts = 1 + std::max(0, options.max_retries);
    for (int attempt = 0; attempt < attempts; ++attempt) {
      if (attempt > 0) ++retries;
      if (!connected) {
        if (modbus_connect(ctx) == -1) {
          last_errno = errno;
          stage = "connect";
          ++transient_failures;
          modbus_close(ctx);
          continue;
        }
        connected = true;
        // A serial line may hold bytes of an answer that came after its timeout.
        if (std::holds_alternative<RtuEndpoint>(endpoint)) modbus_flush(ctx);
        ++connects;
        ++generation;
      }
      if (request(ctx) != -1) {
        ++transactions;
        return;
      }
      last_errno = errno;
      if (const auto code = exception_code_of(last_errno)) {
        ++transactions;
        throw ModbusError(instrument, operation,
                          what + ": Modbus exception " + std::to_string(*code) + " (" +
                              modbus_strerror(last_errno) + ")",
                          false, last_errno, code);
      }
      stage = "request";
      ++transient_failures;
      // A late reply would otherwise be read as the answer to the next request: drop the link.
      modbus_close(ctx);
      connected = false;
    }
    throw ModbusError(instrument, operation,
                      what + ": " + (stage == "connect" ? "connect: " : "") +
                          modbus_strerror(last_errno) + " (" + std::to_string(attempts) +
                          (attempts == 1 ? " attempt)" : " attempts)"),
                      true, last_errno, std::nullopt);
  }
};

Connection::Connection(Endpoint endpoint, ConnectionOptions options, std::string instrument)
    : impl_(std::make_unique<Impl>()) {
  impl_->endpoint = std::move(endpoint);
  impl_->options = options;
  impl_->instrument = instrument + " " + to_uri(impl_->endpoint);
  if (const auto* tcp = std::get_if<TcpEndpoint>(&impl_->endpoint)) {
    // The _pi variant resolves host names as well as numeric addresses.
    impl_->ctx = modbus_new_tcp_pi(tcp->host.c_str(), std::to_string(tcp->port).c_str());
  } else {
    const auto& rtu = std::get<RtuEndpoint>(impl_->endpoint);
    impl_->ctx =
        modbus_new_rtu(rtu.device.c_str(), rtu.baud, rtu.parity, rtu.data_bits, rtu.stop_bits);
  }
  if (impl_->ctx == nullptr) {
    throw ModbusError(impl_->instrument, "open",
                      std::string("modbus_new: ") + modbus_strerror(errno), false, errno,
                      std::nullopt);
  }
  modbus_set_slave(impl_->ctx, unit_of(impl_->endpoint));
  // Recovery is ours (bounded, counted), never libmodbus's own reconnect-and-sleep loops.
  modbus_set_error_recovery(impl_->ctx, MODBUS_ERROR_RECOVERY_NONE);
  const auto ms =
      static_cast<std::uint32_t>(std::max<long long>(1, options.response_timeout.count()));
  modbus_set_response_timeout(impl_->ctx, ms / 1000, (ms % 1000) * 1000);
  modbus_set_byte_timeout(impl_->ctx, ms / 1000, (ms % 1000) * 1000);
}

Connection::~Connection() {
  if (impl_->connected) modbus_close(impl_->ctx);
  modbus_free(impl_->ctx);
}

std::vector<std::uint16_t> Connection::read_holding_registers(const std::string& operation,
                                                              int addr, int count) {
  std::vector<std::uint16_t> out(static_cast<std::size_t>(count));
  impl_->transact(operation, "FC03 read " + range("HR", addr, count), [&](modbus_t* ctx) {
    return modbus_read_registers(ctx, addr, count, out.data());
  });
  return out;
}

std::vector<std::uint16_t> Connection::read_input_registers(const std::string& operation, int addr,
                                                            int count) {
  std::vector<std::uint16_t> out(static_cast<std::size_t>(count));
  impl_->transact(operation, "FC04 read " + range("IR", addr, count), [&](modbus_t* ctx) {
    return modbus_read_input_registers(ctx, addr, count, out.data());
  });
  return out;
}

void Connection::write_register(const std::string& operation, int addr, std::uint16_t value) {
  impl_->transact(operation, "FC06 write " + range("HR", addr, 1),
                  [&](modbus_t* ctx) { return modbus_write_register(ctx, addr, value); });
}

void Connection::write_registers(const std::string& operation, int addr,
                                 std::span<const std::uint16_t> values) {
  const int count = static_cast<int>(values.size());
  impl_->transact(operation, "FC16 write " + range("HR", addr, count), [&](modbus_t* ctx) {
    return modbus_write_registers(ctx, addr, count, values.data());
  });
}

std::vector<bool> Connection::read_coils(const std::string& operation, int addr, int count) {
  std::vector<std::uint8_t> bits(static_cast<std::size_t>(count));
  impl_->transact(operation, "FC01 read " + range("coil", addr, count),
                  [&](modbus_t* ctx) { return modbus_read_bits(ctx, addr, count, bits.data()); });
  return {bits.begin(), bits.end()};
}

void Connection::write_coil(const std::string& operation, int addr, bool on) {
  impl_->transact(operation, "FC05 write " + range("coil", addr, 1),
                  [&](modbus_t* ctx) { return modbus_write_bit(ctx, addr, on ? 1 : 0); });
}

std::uint64_t Connection::generation() const { return impl_->generation.load(); }

ConnectionCounters Connection::counters() const {
  return {impl_->transactions.load(), impl_->connects.load(), impl_->transient_failures.load(),
          impl_->retries.load()};
}

const Endpoint& Connection::endpoint() const { return impl_->endpoint; }
const std::string& Connection::instrument() const { return impl_->instrument; }

void Connection::close() {
  std::lock_guard lock(impl_->mutex);
  if (impl_->connected) modbus_close(impl_->ctx);
  impl_->connected = false;
}

}  // namespace hb::modbus
