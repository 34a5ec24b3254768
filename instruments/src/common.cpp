#include <chrono>
#include <ctime>
#include <thread>

#include "hb/instruments/clock.hpp"
#include "hb/instruments/coil_controller.hpp"
#include "hb/instruments/magnetometer.hpp"

namespace hb::instruments {

namespace {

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
  double now_s() const override {
    return std::chrono::duration<double>(std::chrono::steady_clock::now() - start_).count();
  }
  void sleep_until(double t_s) override {
    std::this_thread::sleep_until(start_ +
                                  std::chrono::duration_cast<std::chrono::steady_clock::duration>(
                                      std::chrono::duration<double>(t_s)));
  }
  bool is_virtual() const override { return false; }

 private:
  std::chrono::steady_clock::time_point start_ = std::chrono::steady_clock::now();
};

class VirtualClock final : public AnchoredClock {
 public:
  double now_s() const override { return now_s_; }
  void sleep_until(double t_s) override {
    if (t_s > now_s_) now_s_ = t_s;
  }
  bool is_virtual() const override { return true; }

 private:
  double now_s_ = 0.0;
};

}  // namespace

std::unique_ptr<Clock> make_real_clock() { return std::make_unique<RealClock>(); }
std::unique_ptr<Clock> make_virtual_clock() { return std::make_unique<VirtualClock>(); }

std::string describe_faults(std::uint16_t faults) {
  static constexpr const char* kNames[] = {
      "overcurrent x",         "overcurrent y",  "overcurrent z",
      "over-temperature",      "interlock open", "watchdog",
      "setpoint out of range", "supply comms",   "open coil"};
  std::string out;
  for (unsigned bit = 0; bit < 16; ++bit) {
    if (!(faults & (1u << bit))) continue;
    if (!out.empty()) out += ", ";
    out += bit < std::size(kNames) ? kNames[bit] : "bit " + std::to_string(bit);
  }
  return out.empty() ? "none" : out;
}

const char* to_string(OutputFormat f) { return f == OutputFormat::ascii ? "ascii" : "binary"; }

}  // namespace hb::instruments
