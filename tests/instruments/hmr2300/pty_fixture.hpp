#pragma once
// A SimWorld on the real clock with the HMR2300 simulator on a pty, for the driver and
// simulator tests. Link paths are unique per process and test so tests can run in parallel.
#include <fcntl.h>
#include <poll.h>
#include <unistd.h>

#include <gtest/gtest.h>

#include <atomic>
#include <chrono>
#include <memory>
#include <string>

#include "hb/instruments/clock.hpp"
#include "hb/sim/hmr2300_pty.hpp"
#include "hb/sim/sensor_model.hpp"

namespace hb::hmr2300::testing {

inline std::string unique_link() {
  static std::atomic<int> n{0};
  return "/tmp/hb-hmr2300-test-" + std::to_string(::getpid()) + "-" + std::to_string(n++) + ".pty";
}

class PtySimTest : public ::testing::Test {
 protected:
  PtySimTest()
      : clock(instruments::make_real_clock()),
        world(std::make_unique<sim::SimWorld>(sim::SimConfig{}, *clock)),
        sim(world->sensor, *clock, unique_link()) {
    sim.start();
  }

  std::unique_ptr<instruments::Clock> clock;
  std::unique_ptr<sim::SimWorld> world;
  sim::Hmr2300Pty sim;
};

// The host end for raw exchanges, with bounded waits.
class RawPort {
 public:
  explicit RawPort(const std::string& path)
      : fd_(::open(path.c_str(), O_RDWR | O_NOCTTY | O_NONBLOCK)) {}
  ~RawPort() {
    if (fd_ >= 0) ::close(fd_);
  }
  bool ok() const { return fd_ >= 0; }
  void send(const std::string& bytes) const {
    ASSERT_EQ(::write(fd_, bytes.data(), bytes.size()), static_cast<ssize_t>(bytes.size()));
  }
  // Bytes up to and including the first CR, or what came within `timeout_s` (then no CR).
  std::string read_line(double timeout_s = 1.0) const { return read_until(timeout_s, true, 0); }
  std::string read_bytes(std::size_t n, double timeout_s = 1.0) const {
    return read_until(timeout_s, false, n);
  }
  std::string exchange(const std::string& cmd) const {
    send(cmd);
    std::string line = read_line();
    if (!line.empty() && line.back() == '\r') line.pop_back();
    return line;
  }

 private:
  std::string read_until(double timeout_s, bool to_cr, std::size_t n) const {
    using Steady = std::chrono::steady_clock;
    const auto deadline = Steady::now() + std::chrono::duration_cast<Steady::duration>(
                                              std::chrono::duration<double>(timeout_s));
    std::string out;
    while (to_cr ? (out.empty() || out.back() != '\r') : out.size() < n) {
      const auto left =
          std::chrono::duration_cast<std::chrono::milliseconds>(deadline - Steady::now());
      if (left.count() <= 0) break;
      pollfd p{fd_, POLLIN, 0};
      if (::poll(&p, 1, static_cast<int>(left.count())) <= 0) continue;
      char c;
      // One byte at a time so nothing after the line is consumed.
      if (::read(fd_, &c, 1) == 1) out += c;
    }
    return out;
  }
  int fd_;
};

}  // namespace hb::hmr2300::testing
