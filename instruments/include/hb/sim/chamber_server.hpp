#pragma once
// The chamber of `bench sim` over Modbus TCP: serves docs/protocols/chamber-modbus.md from a
// sim::ChamberModel to several clients at once (one thread, a select() loop, as the coil
// controller's server does).
//
// Map decisions (the spec leaves them open): HR 7-10 (the setpoint range) are read-only, a
// write answers 02; HR 11+ and IR 26+ are outside the map (02); a setpoint outside the range
// or a negative ramp answers 03, run with an alarm latched 04; a write overlays its words on
// the registers and applies every value it touches (half a float makes a float with the other,
// current half). Unit id: the configured one or 255; any other gets 0x0B.
#include <cstdint>
#include <memory>
#include <string>

#include "hb/sim/chamber_model.hpp"

namespace hb::sim {

class ChamberServer {
 public:
  // Port 0 binds an ephemeral port (see port()). Nothing is bound before start().
  explicit ChamberServer(ChamberModel& chamber, std::string host = "127.0.0.1",
                         std::uint16_t port = 0, int unit = 1);
  ChamberServer(const ChamberServer&) = delete;
  ChamberServer& operator=(const ChamberServer&) = delete;
  ~ChamberServer();  // stop()

  // Binds, listens and starts the server thread; std::system_error if it cannot bind.
  void start();
  void stop();  // closes every connection and joins the thread
  std::uint16_t port() const;
  std::string uri() const;  // "modbus-tcp://127.0.0.1:PORT?unit=1"
  // Closes every client connection (a test's dropped link); returns once done.
  void drop_connections();
  std::uint64_t requests() const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace hb::sim
