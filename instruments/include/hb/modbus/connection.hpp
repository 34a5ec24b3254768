#pragma once
// One Modbus client connection (libmodbus behind a pimpl, so callers never see modbus.h), shared by
// the coil controller, its watchdog feeder thread and the DUT relay: a mutex serialises every
// transaction because a libmodbus context is not thread-safe.
//
// Failure policy: bounded timeouts, no libmodbus error recovery. A transient failure (a
// timeout, a dropped or refused connection, a bad frame) closes the link; the transaction is
// then retried on a fresh connection up to `max_retries` times (counted). A Modbus exception
// is the server's answer and is never retried.
#include <chrono>
#include <cstdint>
#include <memory>
#include <optional>
#include <span>
#include <string>
#include <vector>

#include "hb/instruments/types.hpp"
#include "hb/modbus/endpoint.hpp"

namespace hb::modbus {

struct ConnectionOptions {
  // Per request, and for the TCP connect. Worst case of one call: (1 + max_retries) times
  // (connect + response timeout).
  std::chrono::milliseconds response_timeout{500};
  int max_retries = 1;  // reconnect + retry after a transient failure
};

struct ConnectionCounters {
  std::uint64_t transactions = 0;        // calls that returned a reply (or an exception)
  std::uint64_t connects = 0;            // successful connects, the first one included
  std::uint64_t transient_failures = 0;  // failed attempts: connect, timeout, link, frame
  std::uint64_t retries = 0;             // attempts after a transient failure
};

// An InstrumentError from the Modbus layer. detail() names the request ("FC04 read IR 0-5")
// and modbus_strerror(errno). transient() is false exactly for Modbus exceptions.
class ModbusError : public instruments::InstrumentError {
 public:
  ModbusError(std::string instrument, std::string operation, std::string detail, bool transient,
              int error_number, std::optional<int> exception_code)
      : InstrumentError(std::move(instrument), std::move(operation), std::move(detail), transient),
        error_number_(error_number),
        exception_code_(exception_code) {}
  int error_number() const { return error_number_; }  // errno as libmodbus set it
  // 2 illegal data address, 3 illegal data value, 4 server device failure, ...
  std::optional<int> exception_code() const { return exception_code_; }

 private:
  int error_number_;
  std::optional<int> exception_code_;
};

class Connection {
 public:
  // Does not connect: the first transaction does. `instrument` names the device in errors.
  explicit Connection(Endpoint endpoint, ConnectionOptions options = {},
                      std::string instrument = "coil controller");
  Connection(const Connection&) = delete;
  Connection& operator=(const Connection&) = delete;
  ~Connection();

  // `operation` is the caller's verb for errors ("read_field").
  std::vector<std::uint16_t> read_holding_registers(const std::string& operation, int addr,
                                                    int count);
  std::vector<std::uint16_t> read_input_registers(const std::string& operation, int addr,
                                                  int count);
  void write_register(const std::string& operation, int addr, std::uint16_t value);  // FC06
  void write_registers(const std::string& operation, int addr,
                       std::span<const std::uint16_t> values);                      // FC16
  std::vector<bool> read_coils(const std::string& operation, int addr, int count);  // FC01
  void write_coil(const std::string& operation, int addr, bool on);                 // FC05

  // Increments on every successful connect: a holder of cached device state re-reads it when
  // this changed (the device behind may have restarted).
  std::uint64_t generation() const;
  ConnectionCounters counters() const;
  const Endpoint& endpoint() const;
  const std::string& instrument() const;  // "coil controller modbus-tcp://h:502?unit=1"
  void close();

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace hb::modbus
