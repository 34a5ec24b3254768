#pragma once
// The Modbus TCP side of `bench sim`: serves docs/protocols/coil-controller-modbus.md from a
// sim::CoilSystem, to several clients at once (one thread, a select() loop, like libmodbus's
// tests/bandwidth-server-many-up.c).
//
// Map decisions (the spec leaves them open):
// - Gaps are outside the map: HR 15 and HR 22-31 answer exception 02, as does any request
//   that covers one of them, HR 44+, IR 40+, coil 1+ and DI 2+.
// - HR 13-14 (field_limit_nT) are read-only: a write answers 02, since the writable map does
//   not contain them (03 is kept for values the device refuses).
// - The registers are the device's state: a write overlays its words on the current ones and
//   every value it touches is applied at once (the three setpoint axes in one call). So an
//   FC16 of HR 0-5 applies the setpoint together, and an FC06 (or FC16) that writes half of a
//   float applies the float made of the new half and the current other half.
// - A request touching several blocks applies them in address order; a refused block
//   answers 03/04 and leaves the blocks before it applied.
// - Unit id: the configured one or 255 (Modbus TCP's "no unit"); any other gets 0x0B.
#include <chrono>
#include <cstdint>
#include <memory>
#include <string>

#include "hb/instruments/clock.hpp"
#include "hb/sim/coil_system.hpp"
#include "hb/sim/faults.hpp"

namespace hb::sim {

class ModbusServer {
 public:
  // Port 0 binds an ephemeral port (see port()). Nothing is bound before start().
  explicit ModbusServer(sim::CoilSystem& coils, std::string host = "127.0.0.1",
                        std::uint16_t port = 0, int unit = 1);
  ModbusServer(const ModbusServer&) = delete;
  ModbusServer& operator=(const ModbusServer&) = delete;
  ~ModbusServer();  // stop()

  // Binds, listens and starts the server thread. Throws std::system_error if it cannot bind.
  // After stop() it may be started again, on the same port.
  void start();
  void stop();  // closes every connection and joins the thread
  bool running() const;
  std::uint16_t port() const;  // the bound port, once started
  std::string uri() const;     // "modbus-tcp://127.0.0.1:PORT?unit=1"

  // --- fault injection (docs/simulation.md "Faults a test can inject") ---
  // Waits this long before handling each request. The loop is single-threaded, so every
  // client waits, as behind a busy single-core controller.
  void set_response_delay(std::chrono::milliseconds delay);
  // Closes every client connection; returns once done. New connections are accepted.
  void drop_connections();
  // true: closes the listening socket, so connects are refused (existing clients stay;
  // drop_connections() ends them). false: listens again on the same port. Returns once done.
  void refuse_connections(bool refuse);

  // Scheduled faults (sim/faults.hpp). From now on every request received is counted on the
  // schedule (request 1 is the first one after this call), and this server applies:
  // - per request: drop_connection (the client's socket is closed instead of a reply; the
  //   request is not carried out), modbus_exception (that exception instead of the answer;
  //   not carried out), late_reply (the reply, after delay_ms; the single-threaded loop makes
  //   every client wait). Several on one request: drop, else exception; a delay adds to both.
  // - refuse_connections: the listener and every client are closed; with for_s it listens
  //   again afterwards. Independent of refuse_connections(bool) above: either one refuses.
  // - the coil device faults (latch_fault, interlock_open, stop_server_heartbeat,
  //   sensor_unplug) through the CoilSystem.
  // at_request faults act just before that request is handled; at_s ones on time, traffic or
  // not (the loop wakes for them) on `clock`, which must be the schedule's time line and
  // readable from the server thread (the real clock). The schedule may be shared with the
  // pty sensor and the world: each edge is applied once by whoever takes it first.
  void set_fault_schedule(std::shared_ptr<sim::FaultSchedule> schedule,
                          const instruments::Clock& clock);

  std::uint64_t requests() const;  // requests received since construction
  std::size_t clients() const;     // connections open now

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace hb::sim
