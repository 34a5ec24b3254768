// bench sim: the simulated bench behind the real protocols, in real time, until SIGINT or
// SIGTERM.
#include <csignal>
#include <cstdio>
#include <memory>

#include "cli.hpp"
#include "hb/app/instrument_factory.hpp"
#include "hb/common/errors.hpp"
#include "hb/common/uri.hpp"

namespace hb::cli {

namespace {

struct SimArgs {
  std::string coil_listen = "127.0.0.1:1502";
  std::optional<std::string> hmr2300_link;
  std::optional<std::string> supplies_listen, refmag_listen, chamber_listen;
  std::optional<std::string> config;
  std::optional<unsigned long long> seed;
};

int sim(const SimArgs& a) {
  const auto config = app::load_configuration(a.config);
  app::ProtocolSimulator::Options options;
  try {
    const auto listen = common::parse_host_port(a.coil_listen, "--coil-listen");
    options.coil_host = listen.host;
    options.coil_port = listen.port;
    if (a.supplies_listen) {
      const auto hp = common::parse_host_port(*a.supplies_listen, "--supplies-listen");
      options.supplies_host = hp.host;
      options.supplies_port = hp.port;
    }
    if (a.refmag_listen) {
      const auto hp = common::parse_host_port(*a.refmag_listen, "--refmag-listen");
      options.refmag_host = hp.host;
      options.refmag_port = hp.port;
    }
    if (a.chamber_listen) {
      const auto hp = common::parse_host_port(*a.chamber_listen, "--chamber-listen");
      options.chamber_host = hp.host;
      options.chamber_port = hp.port;
    }
  } catch (const common::UriError& e) {
    throw common::InputError(e.what());
  }
  options.hmr2300_link = a.hmr2300_link;
  options.seed = a.seed;

  // Signals are taken synchronously by this thread; block them before any server thread
  // starts so that none of those threads receives them.
  sigset_t signals;
  sigemptyset(&signals);
  sigaddset(&signals, SIGINT);
  sigaddset(&signals, SIGTERM);
  pthread_sigmask(SIG_BLOCK, &signals, nullptr);

  app::ProtocolSimulator simulator(config, options);
  std::printf("%s\n", simulator.ready_line().c_str());
  std::fflush(stdout);
  int sig = 0;
  sigwait(&signals, &sig);
  simulator.stop();
  std::fprintf(stderr, "bench sim: stopped (%s)\n", sig == SIGINT ? "SIGINT" : "SIGTERM");
  return kPassed;
}

}  // namespace

void add_sim_command(CLI::App& app, Commands& commands) {
  auto a = std::make_shared<SimArgs>();
  auto* c = app.add_subcommand(
      "sim", "The simulated bench behind the real protocols (Modbus TCP, HMR2300 pty, SCPI)");
  c->add_option("--coil-listen", a->coil_listen, "Modbus TCP HOST:PORT")->capture_default_str();
  c->add_option("--hmr2300-link", a->hmr2300_link,
                "Path of the HMR2300 pty link (default: no sensor)");
  c->add_option("--supplies-listen", a->supplies_listen,
                "SCPI supplies x, y, z on HOST:PORT, PORT+1, PORT+2 (default: none)");
  c->add_option("--refmag-listen", a->refmag_listen,
                "SCPI reference magnetometer HOST:PORT (default: none)");
  c->add_option("--chamber-listen", a->chamber_listen,
                "Modbus TCP HOST:PORT of the temperature chamber (default: none)");
  c->add_option("--config", a->config, "Bench configuration (its \"sim\" object)")
      ->envname("BENCH_CONFIG");
  c->add_option("--seed", a->seed, "Seed (default: the configuration's, else 1)");
  commands.push_back({c, [a] { return sim(*a); }});
}

}  // namespace hb::cli
