// The SCPI session's framing and error policy against a scripted peer: replies split across
// writes, replies that never come, garbage, and error queue entries.
#include "hb/scpi/session.hpp"

#include <arpa/inet.h>
#include <gtest/gtest.h>
#include <netinet/in.h>
#include <poll.h>
#include <sys/socket.h>
#include <unistd.h>

#include <atomic>
#include <functional>
#include <mutex>
#include <thread>
#include <utility>
#include <vector>

#include "../test_support.hpp"

namespace hb::scpi {
namespace {

using namespace std::chrono_literals;

// A TCP peer that answers each received line with what `script` returns: zero or more chunks
// written one by one (so one reply may arrive in pieces, or not at all).
class ScriptedPeer {
 public:
  using Script = std::function<std::vector<std::string>(const std::string& line)>;
  explicit ScriptedPeer(Script script) : script_(std::move(script)) {
    listener_ = socket(AF_INET, SOCK_STREAM, 0);
    sockaddr_in addr{};
    addr.sin_family = AF_INET;
    addr.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
    if (bind(listener_, reinterpret_cast<sockaddr*>(&addr), sizeof addr) != 0 ||
        listen(listener_, 4) != 0)
      throw std::runtime_error("listen");
    socklen_t len = sizeof addr;
    getsockname(listener_, reinterpret_cast<sockaddr*>(&addr), &len);
    port_ = ntohs(addr.sin_port);
    thread_ = std::thread([this] { serve(); });
  }
  ~ScriptedPeer() {
    stop_ = true;
    thread_.join();
    close(listener_);
  }
  std::uint16_t port() const { return port_; }
  int connections() const { return connections_; }
  std::vector<std::string> lines() {
    std::lock_guard lock(mutex_);
    return lines_;
  }

 private:
  void serve() {
    while (!stop_) {
      pollfd p{listener_, POLLIN, 0};
      if (poll(&p, 1, 20) <= 0) continue;
      const int fd = accept(listener_, nullptr, nullptr);
      if (fd < 0) continue;
      ++connections_;
      std::string rx;
      char buf[256];
      while (!stop_) {
        pollfd q{fd, POLLIN, 0};
        if (poll(&q, 1, 20) <= 0) continue;
        const auto n = read(fd, buf, sizeof buf);
        if (n <= 0) break;
        rx.append(buf, static_cast<std::size_t>(n));
        for (auto at = rx.find('\n'); at != std::string::npos; at = rx.find('\n')) {
          const std::string line = rx.substr(0, at);
          rx.erase(0, at + 1);
          {
            std::lock_guard lock(mutex_);
            lines_.push_back(line);
          }
          for (const auto& chunk : script_(line)) {
            if (write(fd, chunk.data(), chunk.size()) < 0) break;
            std::this_thread::sleep_for(2ms);
          }
        }
      }
      close(fd);
    }
  }

  Script script_;
  int listener_ = -1;
  std::uint16_t port_ = 0;
  std::thread thread_;
  std::atomic<bool> stop_{false};
  std::atomic<int> connections_{0};
  std::mutex mutex_;
  std::vector<std::string> lines_;
};

SessionOptions quick() {
  SessionOptions o;
  o.timeout = 200ms;
  o.max_retries = 1;
  return o;
}

Session session_to(const ScriptedPeer& peer, SessionOptions o = quick()) {
  return Session(TcpEndpoint{"127.0.0.1", peer.port()}, o, "supply x");
}

TEST(ScpiSession, ReplyInPiecesIsOneLineAndEveryConnectStartsWithCls) {
  ScriptedPeer peer([](const std::string& line) -> std::vector<std::string> {
    if (line == "*IDN?") return {"Mak", "er,PSU", "-1,SN7,", "1.0\r\n"};
    return {};
  });
  Session s = session_to(peer);
  const Idn idn = s.identify();
  EXPECT_EQ(idn.maker, "Maker");
  EXPECT_EQ(idn.model, "PSU-1");
  EXPECT_EQ(idn.firmware, "1.0");
  EXPECT_EQ(peer.lines(), (std::vector<std::string>{"*CLS", "*IDN?"}));
  EXPECT_EQ(s.counters().connects, 1u);
  EXPECT_EQ(s.generation(), 1u);
}

TEST(ScpiSession, CommandIsCheckedWithTheErrorQueueAndARefusalNamesTheCommand) {
  ScriptedPeer peer([n = 0](const std::string& line) mutable -> std::vector<std::string> {
    if (line != "SYST:ERR?") return {};
    // After the second command the queue holds two entries, then none.
    ++n;
    if (n == 2) return {"-222,\"Data out of range\"\n"};
    if (n == 3) return {"-221,\"Settings conflict\"\n"};
    return {"0,\"No error\"\n"};
  });
  Session s = session_to(peer);
  s.command("set_current", "CURR 1");
  const auto e = test::expect_error([&] { s.command("set_current", "CURR 9"); });
  EXPECT_FALSE(e.transient());
  EXPECT_TRUE(
      test::contains(e.what(), "'CURR 9' refused by the device: -222,\"Data out of range\""))
      << e.what();
  EXPECT_TRUE(test::contains(e.what(), "supply x scpi://127.0.0.1:")) << e.what();
  // The whole queue was drained, so the next command is not blamed for the second entry.
  EXPECT_NO_THROW(s.command("set_current", "CURR 0"));
  EXPECT_EQ(s.counters().retries, 0u);  // a device's answer is never retried
}

TEST(ScpiSession, NoReplyIsTransientAndRetriedOnAFreshConnection) {
  std::atomic<int> asked{0};
  ScriptedPeer peer([&](const std::string& line) -> std::vector<std::string> {
    if (line == "MEAS:CURR?" && ++asked == 1) return {};  // the first one is lost
    if (line == "MEAS:CURR?") return {"0.5\n"};
    if (line == "SYST:ERR?") return {"0,\"No error\"\n"};
    return {};
  });
  Session s = session_to(peer);
  EXPECT_DOUBLE_EQ(s.query_number("measure_current", "MEAS:CURR?"), 0.5);
  EXPECT_EQ(s.counters().transient_failures, 1u);
  EXPECT_EQ(s.counters().retries, 1u);
  EXPECT_EQ(s.counters().connects, 2u);
  EXPECT_EQ(peer.connections(), 2);
}

TEST(ScpiSession, AQueryTheDeviceRefusedIsTheDevicesAnswer) {
  ScriptedPeer peer([queued = true](const std::string& line) mutable -> std::vector<std::string> {
    if (line != "SYST:ERR?") return {};  // an unknown query gets no reply
    const bool first = std::exchange(queued, false);
    return {first ? "-113,\"Undefined header\"\n" : "0,\"No error\"\n"};
  });
  Session s = session_to(peer);
  const auto e = test::expect_error([&] { s.query("probe", "FOO?"); });
  EXPECT_FALSE(e.transient()) << e.what();
  EXPECT_TRUE(test::contains(e.what(), "'FOO?' refused by the device: -113")) << e.what();
}

TEST(ScpiSession, SilenceEverywhereIsTransientAfterTheBoundedAttempts) {
  ScriptedPeer peer([](const std::string&) -> std::vector<std::string> { return {}; });
  Session s = session_to(peer);
  const auto t0 = std::chrono::steady_clock::now();
  const auto e = test::expect_error([&] { s.query("measure_current", "MEAS:CURR?"); });
  EXPECT_TRUE(e.transient());
  EXPECT_TRUE(test::contains(e.what(), "no reply to 'MEAS:CURR?' within 200 ms (2 attempts)"))
      << e.what();
  // Each attempt waits for the query and for the error queue: 2 × 2 × 200 ms, not forever.
  EXPECT_LT(std::chrono::steady_clock::now() - t0, 2s);
}

TEST(ScpiSession, GarbageIsTransientAndTheLinkStartsAfresh) {
  std::atomic<int> asked{0};
  ScriptedPeer peer([&](const std::string& line) -> std::vector<std::string> {
    if (line == "MEAS:VOLT?") return {++asked == 1 ? "\x01\x02zz\n" : "3.25\n"};
    return {};
  });
  Session s = session_to(peer);
  const auto e = test::expect_error([&] { s.query_number("measure_voltage", "MEAS:VOLT?"); });
  EXPECT_TRUE(e.transient());
  EXPECT_TRUE(test::contains(e.what(), "is not a number")) << e.what();
  EXPECT_DOUBLE_EQ(s.query_number("measure_voltage", "MEAS:VOLT?"), 3.25);
  EXPECT_EQ(s.generation(), 2u);
}

TEST(ScpiSession, ARefusedConnectIsTransient) {
  std::uint16_t port = 0;
  {
    ScriptedPeer gone([](const std::string&) -> std::vector<std::string> { return {}; });
    port = gone.port();
  }
  Session s(TcpEndpoint{"127.0.0.1", port}, quick(), "supply y");
  const auto e = test::expect_error([&] { s.identify(); });
  EXPECT_TRUE(e.transient());
  EXPECT_TRUE(test::contains(e.what(), "connect: ")) << e.what();
  EXPECT_EQ(s.counters().connects, 0u);
}

}  // namespace
}  // namespace hb::scpi
