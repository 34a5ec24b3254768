// bench serve: the operator station, a web page a technician runs the bench from.
#include <cstdio>
#include <iostream>
#include <memory>

#include "cli.hpp"
#include "hb/app/configuration.hpp"
#include "hb/server/server.hpp"

namespace hb::cli {

namespace {

struct ServeArgs {
  std::string listen = "127.0.0.1:8080";
  std::optional<std::string> config;
  std::string db;
  std::optional<std::string> coil, mag, power;
  std::string recipes = "recipes";
  std::string report_dir = "reports";
  std::optional<std::string> token_file;
  double sim_speed = 0.0;
  std::optional<unsigned long long> seed;
};

int serve(const ServeArgs& a) {
  server::ServeOptions o;
  o.listen = a.listen;
  o.config = app::load_configuration(a.config);
  app::override_instruments(o.config, a.coil, a.mag, a.power);
  o.db_path = a.db;
  o.recipes_dir = a.recipes;
  o.report_dir = a.report_dir;
  if (a.token_file) {
    o.users = server::read_station_users(*a.token_file);
    if (o.users.empty()) o.token = server::read_token_file(*a.token_file);
  }
  o.sim_speed = a.sim_speed;
  o.seed = a.seed;
  return server::serve(o, [](const std::string& url) {
    std::printf("serving %s\n", url.c_str());
    std::fflush(stdout);
  });
}

}  // namespace

void add_serve_command(CLI::App& app, Commands& commands) {
  auto a = std::make_shared<ServeArgs>();
  auto* c = app.add_subcommand(
      "serve", "The operator station: a web page to run the bench from (docs/station.md)");
  c->add_option("--listen", a->listen,
                "HOST:PORT to serve on; an address that is not loopback needs --token-file")
      ->capture_default_str();
  c->add_option("--config", a->config,
                "Bench configuration file (JSON): instruments, station, simulated truth")
      ->envname("BENCH_CONFIG");
  add_db_option(*c, a->db);
  c->add_option(
      "--coil", a->coil,
      "Coil controller: sim | modbus-tcp://HOST:PORT?unit=1 | "
      "modbus-rtu:///dev/ttyX?baud=19200&unit=1 (default: the configuration's, else sim)");
  c->add_option("--mag", a->mag,
                "Magnetometer: sim | hmr2300:///dev/ttyX?baud=9600&id=00 (default: the "
                "configuration's, else sim)");
  c->add_option("--power", a->power,
                "DUT power: sim | coil-relay | none (default: the configuration's, else sim)")
      ->check(CLI::IsMember({"sim", "coil-relay", "none"}));
  c->add_option("--recipes", a->recipes, "Folder of the recipes the page offers")
      ->capture_default_str();
  c->add_option("--report-dir", a->report_dir, "Folder for the reports")->capture_default_str();
  c->add_option("--token-file", a->token_file,
                "File whose first line is the token every API request must carry "
                "(Authorization: Bearer TOKEN)");
  c->add_option("--sim-speed", a->sim_speed,
                "Pace the in-process simulated bench at this many times real time (0: as fast "
                "as it computes)")
      ->capture_default_str();
  c->add_option("--seed", a->seed, "Seed of the simulated bench");
  commands.push_back({c, [a] { return serve(*a); }});
}

}  // namespace hb::cli
