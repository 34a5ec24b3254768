#pragma once
// One SCPI conversation with one instrument over raw TCP or a serial line (Boost.Asio behind a
// pimpl, so callers never see it). A mutex serialises every exchange: a reply belongs to the
// command that asked for it only when nothing else is written in between.
//
// Failure policy, as the Modbus connection's: bounded timeouts, and a transient failure (a
// refused or dropped connection, a reply that does not come in time, a line that is not a
// reply) closes the link, because a late reply would be read as the answer to the next query;
// the exchange is then retried on a fresh connection up to `max_retries` times (counted).
// Every fresh connection starts with *CLS, so an error left in the queue by someone else is
// never blamed on us. An entry of the device's error queue is the device's answer: never
// retried, and never transient.
#include <chrono>
#include <cstdint>
#include <memory>
#include <optional>
#include <string>

#include "hb/instruments/types.hpp"
#include "hb/scpi/endpoint.hpp"
#include "hb/scpi/protocol.hpp"

namespace hb::scpi {

struct SessionOptions {
  // Per reply, and for the TCP connect.
  std::chrono::milliseconds timeout{1000};
  int max_retries = 1;
  // Ask SYST:ERR? after every command (not after queries, whose reply already shows that the
  // device understood them).
  bool check_errors = true;
};

struct SessionCounters {
  std::uint64_t exchanges = 0;           // commands and queries that completed
  std::uint64_t connects = 0;            // successful connects, the first one included
  std::uint64_t transient_failures = 0;  // failed attempts: connect, timeout, link, garbage
  std::uint64_t retries = 0;             // attempts after a transient failure
};

// An InstrumentError of the SCPI layer. detail() names the command ("CURR 1.5") and what went
// wrong; device_error() is the error queue entry when the device refused it.
class ScpiError : public instruments::InstrumentError {
 public:
  ScpiError(std::string instrument, std::string operation, std::string detail, bool transient,
            std::optional<ErrorEntry> device_error = std::nullopt)
      : InstrumentError(std::move(instrument), std::move(operation), std::move(detail), transient),
        device_error_(std::move(device_error)) {}
  const std::optional<ErrorEntry>& device_error() const { return device_error_; }

 private:
  std::optional<ErrorEntry> device_error_;
};

class Session {
 public:
  // Does not connect: the first exchange does. `instrument` names the device in errors.
  Session(Endpoint endpoint, SessionOptions options, std::string instrument);
  Session(const Session&) = delete;
  Session& operator=(const Session&) = delete;
  ~Session();

  // Sends `text` (without terminator), then, with check_errors, SYST:ERR?: an entry other
  // than 0 becomes a ScpiError naming `text`. `operation` is the caller's verb for errors.
  void command(const std::string& operation, const std::string& text);
  // Sends `text` and returns the reply line, terminator and blanks trimmed.
  std::string query(const std::string& operation, const std::string& text);
  // query() of a number; a reply that is not one is a transient failure (a line out of step).
  double query_number(const std::string& operation, const std::string& text);

  Idn identify();  // *IDN?
  void reset();    // *RST, then *CLS

  // Increments on every successful connect: cached device state is re-read when it changed.
  std::uint64_t generation() const;
  SessionCounters counters() const;
  const std::string& instrument() const;  // "supply x scpi://h:5025"
  void close();

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace hb::scpi
