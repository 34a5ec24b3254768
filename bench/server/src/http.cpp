// The station's HTTP side put together: one Asio thread serves the page, the API and the live
// feed (connection: the sessions and the listener; router: what each request is answered;
// security: who may ask). It never waits for the run (which has its own thread) and the run
// never waits for it; a page that is slow, stalled or gone costs only its own connection.
#include <unistd.h>

#include <boost/asio/ip/tcp.hpp>
#include <boost/asio/post.hpp>
#include <boost/asio/signal_set.hpp>
#include <csignal>
#include <filesystem>
#include <iostream>
#include <memory>

#include "connection.hpp"
#include "event_hub.hpp"
#include "hb/app/instrument_factory.hpp"
#include "hb/app/session.hpp"
#include "hb/common/errors.hpp"
#include "hb/common/uri.hpp"
#include "hb/server/server.hpp"
#include "router.hpp"
#include "run_coordinator.hpp"
#include "security.hpp"

namespace hb::server {

namespace asio = boost::asio;
namespace beast = boost::beast;
using tcp = asio::ip::tcp;

int serve(const ServeOptions& o, const std::function<void(const std::string& url)>& ready) {
  common::HostPort listen;
  try {
    listen = common::parse_host_port(o.listen, "--listen");
  } catch (const common::UriError& e) {
    throw common::InputError(e.what());
  }
  std::error_code fs_ec;
  if (!std::filesystem::is_directory(o.recipes_dir, fs_ec))
    throw common::InputError("--recipes " + o.recipes_dir + ": no such folder");
  app::InstrumentOptions instruments;
  instruments.sim_speed = o.sim_speed;
  app::check_instrument_settings(o.config, instruments);

  asio::io_context resolve_io;
  tcp::resolver resolver(resolve_io);
  beast::error_code ec;
  const auto found = resolver.resolve(listen.host, std::to_string(listen.port), ec);
  if (ec || found.empty())
    throw common::InputError("--listen " + o.listen + ": cannot resolve '" + listen.host +
                             "': " + ec.message());
  const tcp::endpoint endpoint = found.begin()->endpoint();
  if (!endpoint.address().is_loopback() && !o.token && o.users.empty())
    throw common::InputError(
        "--listen " + o.listen +
        " is not a loopback address: anyone who can reach it could run "
        "the bench, so give --token-file FILE (every request must then carry the token)");

  // Declared before the I/O context, so they outlive the connections it destroys.
  EventHub hub;
  const auto store = app::open_store_reader(
      o.db_path, [](const std::string& line) { std::cerr << "bench serve: " << line << "\n"; });
  CoordinatorOptions so;
  so.config = o.config;
  so.db_path = o.db_path;
  so.recipes_dir = o.recipes_dir;
  so.report_dir = o.report_dir;
  so.sim_speed = o.sim_speed;
  so.seed = o.seed;
  RunCoordinator station(so, hub);

  asio::io_context io(1);
  Security security;
  security.token = o.token;
  security.users = o.users;
  Router router(station, hub, *store, security);
  auto listener = std::make_shared<Listener>(io, router);
  try {
    listener->listen(endpoint);
  } catch (const boost::system::system_error& e) {
    throw common::InputError("--listen " + o.listen + ": cannot listen: " + e.code().message());
  }
  const tcp::endpoint bound = listener->local_endpoint();
  router.security().port = bound.port();
  router.security().hosts = own_hosts(listen.host, bound);

  // A closed page's socket must not end the process mid-run.
  std::signal(SIGPIPE, SIG_IGN);
  asio::signal_set signals(io, SIGINT, SIGTERM, SIGHUP);
  int exit_code = 0;
  int signals_seen = 0;
  std::function<void()> wait_for_signal = [&] {
    signals.async_wait([&](beast::error_code sig_ec, int) {
      if (sig_ec) return;
      if (++signals_seen == 1) {
        // As `bench run` does: the run stops safely first, then the station ends.
        router.shutting_down = true;
        listener->stop();
        station.shutdown([&io, &exit_code](bool stopped_a_run) {
          asio::post(io, [&io, &exit_code, stopped_a_run] {
            exit_code = stopped_a_run ? 3 : 0;
            io.stop();
          });
        });
      } else {
        static const char msg[] = "bench serve: stopping safely (field to zero, output off)...\n";
        [[maybe_unused]] auto n = write(2, msg, sizeof msg - 1);
      }
      wait_for_signal();
    });
  };
  wait_for_signal();
  listener->accept();
  station.start();

  const auto a = bound.address();
  const std::string shown_host = a.is_v6() ? "[" + a.to_string() + "]" : a.to_string();
  ready("http://" + shown_host + ":" + std::to_string(bound.port()) + "/");
  io.run();
  // The run thread may still be finishing (its last event, the reply it owes): it ends before
  // the connections it would reach are destroyed with the I/O context.
  station.join();
  return exit_code;
}

}  // namespace hb::server
