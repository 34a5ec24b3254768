#pragma once
// The real `bench serve` as a child process, a Beast HTTP client for its API and a reader of
// its live feed (Server-Sent Events), for the station's API tests.
#include <fcntl.h>
#include <signal.h>
#include <spawn.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <boost/asio/connect.hpp>
#include <boost/asio/ip/tcp.hpp>
#include <boost/asio/read.hpp>
#include <boost/asio/write.hpp>
#include <boost/beast/core.hpp>
#include <boost/beast/http.hpp>
#include <chrono>
#include <condition_variable>
#include <filesystem>
#include <fstream>
#include <functional>
#include <map>
#include <mutex>
#include <random>
#include <sstream>
#include <stdexcept>
#include <string>
#include <thread>
#include <vector>

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

extern char** environ;

namespace hb::server_test {

namespace fs = std::filesystem;
namespace asio = boost::asio;
namespace beast = boost::beast;
namespace http = beast::http;
using tcp = asio::ip::tcp;
using nlohmann::json;
using namespace std::chrono_literals;

inline std::string slurp(const fs::path& p) {
  std::ifstream in(p, std::ios::binary);
  std::ostringstream os;
  os << in.rdbuf();
  return os.str();
}

inline void spit(const fs::path& p, const std::string& text) {
  fs::create_directories(p.parent_path());
  std::ofstream(p, std::ios::binary) << text;
}

inline std::string repo(const std::string& rel) { return std::string(HB_SOURCE_DIR) + "/" + rel; }

// A program spawned with its stdout on a pipe (for its first line) and its stderr in a file.
class Child {
 public:
  Child(const fs::path& dir, std::vector<std::string> args, const std::string& name = "child") {
    err_ = dir / (name + ".err");
    int fds[2];
    if (pipe(fds) != 0) throw std::runtime_error("pipe");
    posix_spawn_file_actions_t actions;
    posix_spawn_file_actions_init(&actions);
    posix_spawn_file_actions_adddup2(&actions, fds[1], 1);
    posix_spawn_file_actions_addclose(&actions, fds[0]);
    posix_spawn_file_actions_addopen(&actions, 2, err_.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0644);
    posix_spawn_file_actions_addopen(&actions, 0, "/dev/null", O_RDONLY, 0);
    const std::string cwd = dir.string();
    std::vector<std::string> full = {"/bin/sh", "-c", "cd \"$0\" && exec \"$@\"", cwd};
    full.insert(full.end(), args.begin(), args.end());
    std::vector<char*> argv;
    for (auto& a : full) argv.push_back(a.data());
    argv.push_back(nullptr);
    if (posix_spawn(&pid_, "/bin/sh", &actions, nullptr, argv.data(), environ) != 0)
      throw std::runtime_error("spawn " + args.front());
    posix_spawn_file_actions_destroy(&actions);
    close(fds[1]);
    out_ = fds[0];
    fcntl(out_, F_SETFL, O_NONBLOCK);
  }
  ~Child() {
    if (pid_ > 0) {
      kill(pid_, SIGKILL);
      waitpid(pid_, nullptr, 0);
    }
    if (out_ >= 0) close(out_);
  }
  Child(const Child&) = delete;
  Child& operator=(const Child&) = delete;

  // The first line on stdout, or "" if the program ends or `timeout` passes first.
  std::string first_line(std::chrono::milliseconds timeout = 20s) {
    const auto deadline = std::chrono::steady_clock::now() + timeout;
    std::string line;
    char c;
    while (std::chrono::steady_clock::now() < deadline) {
      const auto n = read(out_, &c, 1);
      if (n == 1) {
        if (c == '\n') return line;
        line += c;
      } else if (n == 0) {
        return line;
      } else {
        std::this_thread::sleep_for(5ms);
      }
    }
    return line;
  }
  // Waits for the exit; -1 when it did not exit within `timeout` (it is then killed).
  int wait(std::chrono::milliseconds timeout = 60s) {
    if (pid_ <= 0) return code_;
    const auto deadline = std::chrono::steady_clock::now() + timeout;
    int status = 0;
    while (waitpid(pid_, &status, WNOHANG) == 0) {
      if (std::chrono::steady_clock::now() > deadline) {
        kill(pid_, SIGKILL);
        waitpid(pid_, &status, 0);
        pid_ = -1;
        return code_ = -1;
      }
      std::this_thread::sleep_for(10ms);
    }
    pid_ = -1;
    return code_ = WIFEXITED(status) ? WEXITSTATUS(status) : -1;
  }
  void signal(int sig) {
    if (pid_ > 0) kill(pid_, sig);
  }
  bool running() {
    if (pid_ <= 0) return false;
    int status = 0;
    if (waitpid(pid_, &status, WNOHANG) == 0) return true;
    pid_ = -1;
    code_ = WIFEXITED(status) ? WEXITSTATUS(status) : -1;
    return false;
  }
  std::string err() const { return slurp(err_); }
  pid_t pid() const { return pid_; }

 private:
  pid_t pid_ = -1;
  int out_ = -1;
  int code_ = -1;
  fs::path err_;
};

struct Reply {
  unsigned status = 0;
  std::map<std::string, std::string> headers;  // lower-case names
  std::string body;
  json j() const {
    try {
      return json::parse(body);
    } catch (const json::exception&) {
      return json{{"not json", body}};
    }
  }
  std::string header(const std::string& name) const {
    const auto it = headers.find(name);
    return it == headers.end() ? "" : it->second;
  }
};

struct Call {
  http::verb method = http::verb::get;
  std::string target = "/";
  std::string body;
  std::optional<std::string> content_type;  // POST default: application/json
  std::optional<std::string> host;          // default: the server's own 127.0.0.1:PORT
  bool no_host = false;
  std::map<std::string, std::string> headers;
};

// Raw bytes on a fresh connection, and all that comes back until the station closes it (or
// `wait` passes); with `read_reply` false, nothing is read.
inline std::string raw_exchange(unsigned short port, const std::string& bytes,
                                bool read_reply = true, std::chrono::milliseconds wait = 5s) {
  asio::io_context io;
  beast::tcp_stream s(io);
  s.connect(tcp::endpoint(asio::ip::make_address("127.0.0.1"), port));
  s.expires_after(wait);
  beast::error_code ec;
  asio::write(s, asio::buffer(bytes), ec);
  std::string out;
  if (!read_reply) return out;
  char buf[4096];
  for (;;) {
    const auto n = s.read_some(asio::buffer(buf), ec);
    if (ec) break;
    out.append(buf, n);
  }
  return out;
}

// One request on a fresh connection, as a Beast client.
inline Reply request(unsigned short port, const Call& c, const std::optional<std::string>& token) {
  asio::io_context io;
  beast::tcp_stream stream(io);
  stream.expires_after(30s);
  stream.connect(tcp::endpoint(asio::ip::make_address("127.0.0.1"), port));
  http::request<http::string_body> req{c.method, c.target, 11};
  if (!c.no_host)
    req.set(http::field::host, c.host ? *c.host : "127.0.0.1:" + std::to_string(port));
  if (token) req.set(http::field::authorization, "Bearer " + *token);
  if (c.method == http::verb::post && !c.content_type)
    req.set(http::field::content_type, "application/json");
  if (c.content_type && !c.content_type->empty())
    req.set(http::field::content_type, *c.content_type);
  for (const auto& [k, v] : c.headers) req.set(k, v);
  req.body() = c.body;
  req.prepare_payload();
  http::write(stream, req);
  beast::flat_buffer buffer;
  http::response_parser<http::string_body> parser;
  parser.body_limit(64 * 1024 * 1024);
  http::read(stream, buffer, parser);
  const auto& res = parser.get();
  Reply r;
  r.status = res.result_int();
  for (const auto& f : res) {
    std::string name(f.name_string());
    for (auto& ch : name) ch = static_cast<char>(std::tolower(static_cast<unsigned char>(ch)));
    r.headers[name] = std::string(f.value());
  }
  r.body = res.body();
  beast::error_code ec;
  stream.socket().shutdown(tcp::socket::shutdown_both, ec);
  return r;
}

struct Event {
  std::string name;
  json data;
};

// A page's live feed: reads /api/events on its own thread and keeps every event.
class Feed {
 public:
  Feed(unsigned short port, const std::optional<std::string>& token = std::nullopt,
       bool read = true)
      : socket_(io_) {
    socket_.connect(tcp::endpoint(asio::ip::make_address("127.0.0.1"), port));
    std::string req =
        "GET /api/events HTTP/1.1\r\nHost: 127.0.0.1:" + std::to_string(port) + "\r\n";
    if (token) req += "Authorization: Bearer " + *token + "\r\n";
    req += "\r\n";
    asio::write(socket_, asio::buffer(req));
    if (read) thread_ = std::thread([this] { loop(); });
  }
  ~Feed() { close(); }
  void close() {
    beast::error_code ec;
    socket_.shutdown(tcp::socket::shutdown_both, ec);
    socket_.close(ec);
    if (thread_.joinable()) thread_.join();
  }

  // Waits until an event satisfies `pred` (given every event so far); false on timeout.
  bool wait_for(const std::function<bool(const std::vector<Event>&)>& pred,
                std::chrono::milliseconds timeout = 60s) {
    std::unique_lock lock(mutex_);
    return cv_.wait_for(lock, timeout, [&] { return pred(events_); });
  }
  bool wait_event(const std::string& name, std::chrono::milliseconds timeout = 60s) {
    return wait_for(
        [&](const std::vector<Event>& es) {
          for (const auto& e : es)
            if (e.name == name) return true;
          return false;
        },
        timeout);
  }
  std::vector<Event> events() {
    std::lock_guard lock(mutex_);
    return events_;
  }
  std::string head() {
    std::lock_guard lock(mutex_);
    return head_;
  }

 private:
  void loop() {
    std::string buffer;
    bool in_body = false;
    char chunk[4096];
    for (;;) {
      beast::error_code ec;
      const auto n = socket_.read_some(asio::buffer(chunk), ec);
      if (ec) break;
      buffer.append(chunk, n);
      std::lock_guard lock(mutex_);
      if (!in_body) {
        const auto end = buffer.find("\r\n\r\n");
        if (end == std::string::npos) continue;
        head_ = buffer.substr(0, end);
        buffer.erase(0, end + 4);
        in_body = true;
      }
      std::size_t cut;
      while ((cut = buffer.find("\n\n")) != std::string::npos) {
        const std::string block = buffer.substr(0, cut);
        buffer.erase(0, cut + 2);
        Event e;
        std::istringstream lines(block);
        std::string line, data;
        while (std::getline(lines, line)) {
          if (line.rfind("event: ", 0) == 0) e.name = line.substr(7);
          if (line.rfind("data: ", 0) == 0) data += line.substr(6);
        }
        if (e.name.empty()) continue;
        e.data = json::parse(data);
        events_.push_back(std::move(e));
      }
      cv_.notify_all();
    }
    std::lock_guard lock(mutex_);
    closed_ = true;
    cv_.notify_all();
  }

  asio::io_context io_;
  tcp::socket socket_;
  std::thread thread_;
  std::mutex mutex_;
  std::condition_variable cv_;
  std::vector<Event> events_;
  std::string head_;
  bool closed_ = false;
};

// A folder per test with a recipes folder: the shipped quick recipe, the same with a prompt
// first, one that does not load, the schema (not a recipe) and a link that leads outside.
class StationTest : public ::testing::Test {
 protected:
  void SetUp() override {
    std::random_device rd;
    dir_ = fs::temp_directory_path() /
           ("hb-serve-" + std::to_string(rd()) + "-" + std::to_string(rd()));
    fs::create_directories(dir_ / "recipes");
    fs::copy_file(repo("recipes/quick.json"), dir_ / "recipes/quick.json");
    fs::copy_file(repo("recipes/recipe.schema.json"), dir_ / "recipes/recipe.schema.json");
    auto quick = json::parse(slurp(repo("recipes/quick.json")));
    quick["recipe"] = "quick-prompt";
    quick["steps"].insert(
        quick["steps"].begin(),
        json{{"prompt", {{"message", "Mount the sensor <b>DUT</b> & close the door"}}}});
    spit(dir_ / "recipes/quick-prompt.json", quick.dump(2));
    auto broken = json::parse(slurp(repo("recipes/quick.json")));
    broken["steps"][1]["axis_sweep"]["levls_nT"] = json::array({1000});
    spit(dir_ / "recipes/broken.json", broken.dump(2));
    spit(dir_ / "outside.json", slurp(repo("recipes/quick.json")));
    fs::create_symlink(dir_ / "outside.json", dir_ / "recipes/escape.json");
  }
  void TearDown() override {
    server_.reset();
    if (!HasFailure()) fs::remove_all(dir_);
  }

  // Starts `bench serve` in the test folder on a free loopback port; returns its URL line.
  std::string serve(std::vector<std::string> extra = {}) {
    std::vector<std::string> args = {HB_BENCH_EXE, "serve",   "--db",         "bench.db",
                                     "--recipes",  "recipes", "--report-dir", "reports"};
    if (std::find(extra.begin(), extra.end(), "--listen") == extra.end())
      args.insert(args.end(), {"--listen", "127.0.0.1:0"});
    args.insert(args.end(), extra.begin(), extra.end());
    server_ = std::make_unique<Child>(dir_, args, "serve");
    const std::string line = server_->first_line();
    const auto colon = line.rfind(':');
    if (line.rfind("serving http://", 0) != 0 || colon == std::string::npos)
      throw std::runtime_error("bench serve did not start: '" + line + "'\n" + server_->err());
    port_ = static_cast<unsigned short>(std::stoi(line.substr(colon + 1)));
    return line;
  }

  Reply get(const std::string& target) {
    Call c;
    c.target = target;
    return request(port_, c, token_);
  }
  Reply post(const std::string& target, const json& body) {
    Call c;
    c.method = http::verb::post;
    c.target = target;
    c.body = body.dump();
    return request(port_, c, token_);
  }
  Reply call(Call c) { return request(port_, c, token_); }

  // Polls the status until `pred` holds; the last status seen.
  json wait_status(const std::function<bool(const json&)>& pred,
                   std::chrono::milliseconds timeout = 30s) {
    const auto deadline = std::chrono::steady_clock::now() + timeout;
    json s;
    while (std::chrono::steady_clock::now() < deadline) {
      s = get("/api/status").j();
      if (pred(s)) return s;
      std::this_thread::sleep_for(50ms);
    }
    ADD_FAILURE() << "status never matched; last: " << s.dump();
    return s;
  }

  json wait_run_end(int64_t id, std::chrono::milliseconds timeout = 60s) {
    const auto deadline = std::chrono::steady_clock::now() + timeout;
    json r;
    while (std::chrono::steady_clock::now() < deadline) {
      r = get("/api/runs/" + std::to_string(id)).j();
      if (r.value("status", "") != "running" && get("/api/status").j()["state"] == "idle") return r;
      std::this_thread::sleep_for(50ms);
    }
    ADD_FAILURE() << "run " << id << " never ended; last: " << r.dump();
    return r;
  }

  fs::path dir_;
  std::unique_ptr<Child> server_;
  unsigned short port_ = 0;
  std::optional<std::string> token_;
};

// Every refusal of the API is JSON {"error": "..."} with the status given.
#define EXPECT_REFUSED(reply, code)                                                              \
  do {                                                                                           \
    const auto& r_ = (reply);                                                                    \
    EXPECT_EQ(r_.status, static_cast<unsigned>(code)) << r_.body;                                \
    EXPECT_TRUE(r_.j().contains("error") && r_.j()["error"].is_string()) << r_.body;             \
    EXPECT_NE(r_.header("content-type").find("application/json"), std::string::npos) << r_.body; \
  } while (0)

}  // namespace hb::server_test
