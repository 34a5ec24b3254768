// bench sim: the simulated bench behind the real protocols, in real time, one physics model
// for both (simulation.md): the coil controller as a Modbus TCP server, the HMR2300 on a pty.
// The config's sim.faults schedule (world.faults) goes to both servers; each drives its own
// timed faults from its serving loop, so no fault thread runs here (sim/faults.hpp).
#include <csignal>
#include <cstdio>
#include <optional>

#include <fmt/format.h>

#include "bench_config.hpp"
#include "commands.hpp"
#include "errors.hpp"
#include "hb/hmr2300/pty_sim.hpp"
#include "hb/modbus/sim_server.hpp"
#include "hb/sim/sensor_model.hpp"

namespace hb::bench {

namespace {

std::pair<std::string, std::uint16_t> parse_listen(const std::string& s) {
  const auto colon = s.rfind(':');
  if (colon == std::string::npos || colon == 0)
    throw UsageError("--coil-listen: expected HOST:PORT, got '" + s + "'");
  const std::string port_text = s.substr(colon + 1);
  char* end = nullptr;
  const long port = std::strtol(port_text.c_str(), &end, 10);
  if (port_text.empty() || *end != '\0' || port < 0 || port > 65535)
    throw UsageError("--coil-listen: port must be 0..65535, got '" + port_text + "'");
  return {s.substr(0, colon), static_cast<std::uint16_t>(port)};
}

}  // namespace

int cmd_sim(const SimArgs& a) {
  auto config = load_bench_config(a.config);
  if (a.seed) config.sim.seed = *a.seed;
  const auto [host, port] = parse_listen(a.coil_listen);

  // Signals are taken synchronously by this thread; block them before any server thread
  // starts so that none of those threads receives them.
  sigset_t signals;
  sigemptyset(&signals);
  sigaddset(&signals, SIGINT);
  sigaddset(&signals, SIGTERM);
  pthread_sigmask(SIG_BLOCK, &signals, nullptr);

  auto clock = instruments::make_real_clock();
  sim::SimWorld world(config.sim, *clock);
  modbus::ModbusSimServer coil_server(world.coil, host, port);
  coil_server.set_fault_schedule(world.faults, *clock);
  coil_server.start();
  std::optional<hmr2300::Hmr2300PtySim> sensor_server;
  if (a.hmr2300_link) {
    sensor_server.emplace(world.sensor, *clock, *a.hmr2300_link);
    sensor_server->set_fault_schedule(world.faults,
                                      [&world](bool on) { world.coil.set_dut_power(on); });
    sensor_server->start();
  }
  fmt::print("ready coil={} hmr2300={} serial={} seed={} faults={}\n", coil_server.uri(),
             a.hmr2300_link ? *a.hmr2300_link : "-", config.sim.sensor.serial, config.sim.seed,
             world.faults->size());
  std::fflush(stdout);

  int sig = 0;
  sigwait(&signals, &sig);
  if (sensor_server) sensor_server->stop();
  coil_server.stop();
  std::fprintf(stderr, "bench sim: stopped (%s)\n", sig == SIGINT ? "SIGINT" : "SIGTERM");
  return kPassed;
}

}  // namespace hb::bench
