// Whether watching slows a run: the same recipe run from `bench serve` with no page open,
// then with 20 pages following the live feed and one that connects and never reads. Prints
// both wall times and their ratio (the station's promise: within 10 %).
//
//   bench_station_load                      # quick.json in real time against `bench sim`
//   bench_station_load --in-process --recipe hmr2300-paper.json   # unpaced, CPU-bound
//
// Options: --recipe FILE (in recipes/), --clients N (20), --in-process, --repeat N (1).
//
//   bench_station_load --status-under-load  # /api/status while slow answers are being made
//
// With --status-under-load: the recipes folder also holds a recipe of --long-steps N plan
// steps (99 990); after one quick run, /api/recipes is asked for (its first listing checks
// and predicts the long recipe) while --pdfs N (20) PDF reports of the run are rendered at
// once; meanwhile /api/status is asked every 20 ms. Prints the listing's time, a second
// listing's (from the cache), and the status latencies (median, 99th percentile, largest).
#include <fcntl.h>
#include <signal.h>
#include <spawn.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <atomic>
#include <boost/asio/connect.hpp>
#include <boost/asio/ip/tcp.hpp>
#include <boost/asio/read.hpp>
#include <boost/asio/write.hpp>
#include <chrono>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <memory>
#include <nlohmann/json.hpp>
#include <random>
#include <stdexcept>
#include <string>
#include <thread>
#include <vector>

#include "hb/instruments/sensor_catalog.hpp"

extern char** environ;

namespace {

namespace fs = std::filesystem;
namespace asio = boost::asio;
using tcp = asio::ip::tcp;
using nlohmann::json;
using Clock = std::chrono::steady_clock;

struct Child {
  pid_t pid = -1;
  int out = -1;
  Child(const fs::path& dir, std::vector<std::string> args, const std::string& log) {
    int fds[2];
    if (pipe(fds) != 0) throw std::runtime_error("pipe");
    posix_spawn_file_actions_t a;
    posix_spawn_file_actions_init(&a);
    posix_spawn_file_actions_adddup2(&a, fds[1], 1);
    posix_spawn_file_actions_addclose(&a, fds[0]);
    posix_spawn_file_actions_addopen(&a, 2, (dir / log).c_str(), O_WRONLY | O_CREAT | O_TRUNC,
                                     0644);
    std::vector<std::string> full = {"/bin/sh", "-c", "cd \"$0\" && exec \"$@\"", dir.string()};
    full.insert(full.end(), args.begin(), args.end());
    std::vector<char*> argv;
    for (auto& s : full) argv.push_back(s.data());
    argv.push_back(nullptr);
    if (posix_spawn(&pid, "/bin/sh", &a, nullptr, argv.data(), environ) != 0)
      throw std::runtime_error("spawn");
    posix_spawn_file_actions_destroy(&a);
    close(fds[1]);
    out = fds[0];
  }
  std::string line() {
    std::string s;
    char c;
    while (read(out, &c, 1) == 1 && c != '\n') s += c;
    return s;
  }
  ~Child() {
    if (pid > 0) {
      kill(pid, SIGTERM);
      waitpid(pid, nullptr, 0);
    }
    if (out >= 0) close(out);
  }
};

std::string http(unsigned short port, const std::string& method, const std::string& target,
                 const std::string& body = "") {
  asio::io_context io;
  tcp::socket s(io);
  s.connect(tcp::endpoint(asio::ip::make_address("127.0.0.1"), port));
  std::string req = method + " " + target + " HTTP/1.1\r\nHost: 127.0.0.1:" + std::to_string(port) +
                    "\r\nConnection: close\r\n";
  if (method == "POST")
    req +=
        "Content-Type: application/json\r\nContent-Length: " + std::to_string(body.size()) + "\r\n";
  req += "\r\n" + body;
  asio::write(s, asio::buffer(req));
  std::string out;
  char buf[8192];
  boost::system::error_code ec;
  for (;;) {
    const auto n = s.read_some(asio::buffer(buf), ec);
    if (ec) break;
    out.append(buf, n);
  }
  const auto head = out.find("\r\n\r\n");
  return head == std::string::npos ? "" : out.substr(head + 4);
}

// A page on the live feed: reads and counts what comes, or (stalled) never reads at all.
class Page {
 public:
  Page(unsigned short port, bool stalled) : socket_(io_) {
    socket_.connect(tcp::endpoint(asio::ip::make_address("127.0.0.1"), port));
    if (stalled) {
      // The smallest receive buffer, so the station meets a page that does not read at once.
      socket_.set_option(asio::socket_base::receive_buffer_size(4096));
    }
    const std::string req =
        "GET /api/events HTTP/1.1\r\nHost: 127.0.0.1:" + std::to_string(port) + "\r\n\r\n";
    asio::write(socket_, asio::buffer(req));
    if (!stalled)
      thread_ = std::thread([this] {
        char buf[16384];
        boost::system::error_code ec;
        for (;;) {
          const auto n = socket_.read_some(asio::buffer(buf), ec);
          if (ec) break;
          bytes_ += n;
        }
      });
  }
  ~Page() {
    boost::system::error_code ec;
    socket_.shutdown(tcp::socket::shutdown_both, ec);
    socket_.close(ec);
    if (thread_.joinable()) thread_.join();
  }
  std::size_t bytes() const { return bytes_; }

 private:
  asio::io_context io_;
  tcp::socket socket_;
  std::thread thread_;
  std::atomic<std::size_t> bytes_{0};
};

// Starts a run and waits for its end; the wall time from the request to the end.
double timed_run(unsigned short port, const std::string& recipe) {
  const auto t0 = Clock::now();
  const json started =
      json::parse(http(port, "POST", "/api/runs", json{{"recipe", recipe}}.dump()));
  if (!started.contains("id")) throw std::runtime_error("the run did not start: " + started.dump());
  const std::string run = "/api/runs/" + std::to_string(started["id"].get<long long>());
  for (;;) {
    const json s = json::parse(http(port, "GET", "/api/status"));
    if (s["state"] == "idle") break;
    std::this_thread::sleep_for(std::chrono::milliseconds(100));
  }
  const double wall = std::chrono::duration<double>(Clock::now() - t0).count();
  const json r = json::parse(http(port, "GET", run));
  if (r["status"] != "completed") throw std::runtime_error("the run did not complete: " + r.dump());
  return wall;
}

json long_recipe(std::size_t steps) {
  json r = json::parse(std::ifstream(std::string(HB_SOURCE_DIR) + "/recipes/quick.json"));
  r.erase("$schema");
  r["recipe"] = "long";
  r["limits"]["max_field_nT"] = 1e6;
  json kept = json::array({r["steps"][0]});
  const std::size_t per_axis = steps / 3;
  for (std::size_t from = 1; from <= per_axis; from += 10000)
    kept.push_back({{"axis_sweep",
                     {{"axes", {"x", "y", "z"}},
                      {"levels_nT",
                       {{"from", from}, {"to", std::min(per_axis, from + 9999)}, {"step", 1}}}}}});
  kept.push_back(r["steps"][2]);
  r["steps"] = kept;
  return r;
}

double since_s(Clock::time_point t0) {
  return std::chrono::duration<double>(Clock::now() - t0).count();
}

// The status latencies while a first listing and `pdfs` renders are under way.
void status_under_load(unsigned short port, int pdfs) {
  const json started =
      json::parse(http(port, "POST", "/api/runs", json{{"recipe", "quick"}}.dump()));
  if (!started.contains("id")) throw std::runtime_error("the run did not start: " + started.dump());
  const std::string report =
      "/api/runs/" + std::to_string(started["id"].get<long long>()) + "/report.pdf";
  while (json::parse(http(port, "GET", "/api/status"))["state"] != "idle")
    std::this_thread::sleep_for(std::chrono::milliseconds(50));

  std::atomic<bool> done{false};
  double listing_s = 0.0;
  std::vector<std::thread> load;
  load.emplace_back([&] {
    const auto t0 = Clock::now();
    http(port, "GET", "/api/recipes");
    listing_s = since_s(t0);
  });
  for (int i = 0; i < pdfs; ++i) load.emplace_back([&] { http(port, "GET", report); });
  std::vector<double> latencies;
  std::thread watcher([&] {
    while (!done) {
      const auto t0 = Clock::now();
      http(port, "GET", "/api/status");
      latencies.push_back(since_s(t0));
      std::this_thread::sleep_for(std::chrono::milliseconds(20));
    }
  });
  for (auto& t : load) t.join();
  done = true;
  watcher.join();
  const auto t1 = Clock::now();
  http(port, "GET", "/api/recipes");
  const double again_s = since_s(t1);
  std::sort(latencies.begin(), latencies.end());
  const auto at = [&](double q) {
    return latencies.empty() ? 0.0
                             : latencies[std::min(latencies.size() - 1,
                                                  static_cast<std::size_t>(q * latencies.size()))];
  };
  std::printf(
      "first /api/recipes %.2f s, second %.2f s; %d PDFs; /api/status over %zu requests: median "
      "%.1f ms, p99 %.1f ms, max %.1f ms\n",
      listing_s, again_s, pdfs, latencies.size(), at(0.5) * 1e3, at(0.99) * 1e3,
      latencies.empty() ? 0.0 : latencies.back() * 1e3);
}

}  // namespace

int main(int argc, char** argv) {
  std::string recipe = "quick.json";
  int clients = 20;
  bool in_process = false;
  int repeat = 1;
  bool under_load = false;
  std::size_t long_steps = 99990;
  int pdfs = 20;
  for (int i = 1; i < argc; ++i) {
    const std::string a = argv[i];
    if (a == "--recipe" && i + 1 < argc)
      recipe = argv[++i];
    else if (a == "--clients" && i + 1 < argc)
      clients = std::stoi(argv[++i]);
    else if (a == "--repeat" && i + 1 < argc)
      repeat = std::stoi(argv[++i]);
    else if (a == "--in-process")
      in_process = true;
    else if (a == "--status-under-load")
      under_load = in_process = true;
    else if (a == "--long-steps" && i + 1 < argc)
      long_steps = std::stoul(argv[++i]);
    else if (a == "--pdfs" && i + 1 < argc)
      pdfs = std::stoi(argv[++i]);
    else {
      std::fprintf(stderr,
                   "usage: %s [--recipe FILE] [--clients N] [--in-process] [--repeat N] "
                   "[--status-under-load [--long-steps N] [--pdfs N]]\n",
                   argv[0]);
      return 2;
    }
  }
  std::random_device rd;
  const fs::path dir = fs::temp_directory_path() / ("hb-load-" + std::to_string(rd()));
  fs::create_directories(dir / "recipes");
  fs::copy_file(std::string(HB_SOURCE_DIR) + "/recipes/" + recipe, dir / "recipes" / recipe);
  const std::string name = fs::path(recipe).stem().string();
  if (under_load) {
    if (recipe != "quick.json")
      fs::copy_file(std::string(HB_SOURCE_DIR) + "/recipes/quick.json", dir / "recipes/quick.json");
    std::ofstream(dir / "recipes/long.json") << long_recipe(long_steps).dump();
  }

  std::unique_ptr<Child> sim;
  std::vector<std::string> serve = {HB_BENCH_EXE,   "serve",    "--listen",  "127.0.0.1:0",
                                    "--db",         "bench.db", "--recipes", "recipes",
                                    "--report-dir", "reports"};
  if (!in_process) {
    sim = std::make_unique<Child>(
        dir,
        std::vector<std::string>{HB_BENCH_EXE, "sim", "--coil-listen", "127.0.0.1:0",
                                 "--hmr2300-link", (dir / "pty").string()},
        "sim.err");
    const std::string ready = sim->line();
    const auto p = ready.find("coil=");
    if (p == std::string::npos) throw std::runtime_error("bench sim: " + ready);
    serve.insert(serve.end(),
                 {"--coil", ready.substr(p + 5, ready.find(' ', p) - p - 5), "--mag",
                  "hmr2300://" + (dir / "pty").string() +
                      "?baud=" + std::to_string(hb::instruments::kHmr2300.factory_baud) + "&id=00",
                  "--power", "coil-relay"});
  }
  Child station(dir, serve, "serve.err");
  const std::string line = station.line();
  const auto port = static_cast<unsigned short>(std::stoi(line.substr(line.rfind(':') + 1)));
  for (int i = 0; i < 100; ++i) {
    const json s = json::parse(http(port, "GET", "/api/status"));
    if (s["instruments"]["source"] == "monitor" && s["sensor_serial"].is_string()) break;
    std::this_thread::sleep_for(std::chrono::milliseconds(100));
  }

  if (under_load) {
    status_under_load(port, pdfs);
    fs::remove_all(dir);
    return 0;
  }
  std::printf("recipe %s, %s, %d pages reading + 1 that never reads\n", recipe.c_str(),
              in_process ? "in-process simulated bench, unpaced"
                         : "real drivers against bench sim, real time",
              clients);
  for (int r = 0; r < repeat; ++r) {
    const double alone = timed_run(port, name);
    std::vector<std::unique_ptr<Page>> pages;
    for (int i = 0; i < clients; ++i) pages.push_back(std::make_unique<Page>(port, false));
    Page stalled(port, true);
    std::this_thread::sleep_for(std::chrono::milliseconds(300));
    const double watched = timed_run(port, name);
    std::size_t bytes = 0;
    for (const auto& p : pages) bytes += p->bytes();
    std::printf(
        "no pages: %.2f s   %d pages + 1 stalled: %.2f s   ratio %.3f   (%.0f kB sent to each "
        "page)\n",
        alone, clients, watched, watched / alone, clients ? bytes / 1024.0 / clients : 0.0);
    std::fflush(stdout);
  }
  fs::remove_all(dir);
  return 0;
}
