#pragma once
// The simulated supply cage behind SCPI over raw TCP (`bench sim --supplies-listen`,
// `--refmag-listen`): one server per instrument, each on its own port, as a bench of real
// supplies has one address per supply. Every server runs its own thread; each accepts any
// number of clients, which share the device and its error queue, as on most instruments.
#include <cstdint>
#include <memory>
#include <string>

#include "hb/sim/supply_cage.hpp"

namespace hb::sim {

class ScpiServer {
 public:
  // A bipolar supply (docs/protocols/scpi-supply.md).
  static std::unique_ptr<ScpiServer> supply(BipolarSupplyModel& model, std::string host,
                                            std::uint16_t port);
  // The reference magnetometer (docs/protocols/reference-magnetometer.md).
  static std::unique_ptr<ScpiServer> reference(SimCage& cage, std::string host, std::uint16_t port);
  ScpiServer(const ScpiServer&) = delete;
  ScpiServer& operator=(const ScpiServer&) = delete;
  ~ScpiServer();  // stop()

  // Binds, listens and starts the thread; port 0 binds an ephemeral port. Throws
  // std::system_error if it cannot bind.
  void start();
  void stop();  // closes every connection and joins the thread
  std::uint16_t port() const;
  std::string uri() const;  // "scpi://127.0.0.1:PORT"
  void drop_connections();  // closes every client connection (a test's dropped link)

  struct Device;  // the command set behind the port

 private:
  ScpiServer(std::unique_ptr<Device> device, std::string host, std::uint16_t port);
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

// Starts three supply servers on PORT, PORT+1 and PORT+2 (x, y, z). With port 0 the first
// is ephemeral and the others follow it (a few tries if a neighbour is taken).
std::array<std::unique_ptr<ScpiServer>, 3> start_supply_servers(SimCage& cage,
                                                                const std::string& host,
                                                                std::uint16_t port);

}  // namespace hb::sim
