#include <chrono>
#include <cstdio>
#include <ctime>
#include <stdexcept>
#include <thread>

#include "hb/instruments/clock.hpp"

namespace hb::instruments {

std::string iso_utc(std::chrono::system_clock::time_point tp) {
  const auto ms =
      std::chrono::duration_cast<std::chrono::milliseconds>(tp.time_since_epoch()).count();
  const std::time_t secs = static_cast<std::time_t>(ms / 1000);
  std::tm tm{};
  gmtime_r(&secs, &tm);
  char buf[40];
  std::strftime(buf, sizeof buf, "%Y-%m-%dT%H:%M:%S", &tm);
  char out[48];
  std::snprintf(out, sizeof out, "%s.%03dZ", buf, static_cast<int>(ms % 1000));
  return out;
}

namespace {

class AnchoredClock : public Clock {
 public:
  std::string wall_time_iso(double t_s) const override {
    return iso_utc(wall_anchor_ + std::chrono::duration_cast<std::chrono::system_clock::duration>(
                                      std::chrono::duration<double>(t_s)));
  }

 private:
  std::chrono::system_clock::time_point wall_anchor_ = std::chrono::system_clock::now();
};

class RealClock final : public AnchoredClock {
 public:
  bool waits_in_real_time() const override { return true; }
  double now_s() const override {
    return std::chrono::duration<double>(std::chrono::steady_clock::now() - start_).count();
  }
  void sleep_until(double t_s) override {
    std::this_thread::sleep_until(start_ +
                                  std::chrono::duration_cast<std::chrono::steady_clock::duration>(
                                      std::chrono::duration<double>(t_s)));
  }

 private:
  std::chrono::steady_clock::time_point start_ = std::chrono::steady_clock::now();
};

class VirtualClock final : public AnchoredClock {
 public:
  bool waits_in_real_time() const override { return false; }
  double now_s() const override { return now_s_; }
  void sleep_until(double t_s) override {
    if (t_s > now_s_) now_s_ = t_s;
  }

 private:
  double now_s_ = 0.0;
};

// A virtual clock held back to real time: a jump of dt on the virtual time line is not
// taken before dt / speed of real time has passed since the clock was made.
class PacedClock final : public AnchoredClock {
 public:
  explicit PacedClock(double speed) : speed_(speed) {}
  bool waits_in_real_time() const override { return true; }
  double now_s() const override { return now_s_; }
  void sleep_until(double t_s) override {
    if (t_s <= now_s_) return;
    std::this_thread::sleep_until(real_start_ +
                                  std::chrono::duration_cast<std::chrono::steady_clock::duration>(
                                      std::chrono::duration<double>(t_s / speed_)));
    now_s_ = t_s;
  }

 private:
  double speed_;
  double now_s_ = 0.0;
  std::chrono::steady_clock::time_point real_start_ = std::chrono::steady_clock::now();
};

}  // namespace

std::unique_ptr<Clock> make_real_clock() { return std::make_unique<RealClock>(); }
std::unique_ptr<Clock> make_virtual_clock() { return std::make_unique<VirtualClock>(); }
std::unique_ptr<Clock> make_paced_clock(double speed) {
  if (!(speed > 0.0)) throw std::invalid_argument("make_paced_clock: speed must be > 0");
  return std::make_unique<PacedClock>(speed);
}

}  // namespace hb::instruments
