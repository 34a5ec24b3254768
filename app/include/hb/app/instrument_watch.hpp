#pragma once
// What the instruments did, for a front end that shows them (the station's Bench panel)
// without talking to them itself. Two sources tell an InstrumentObserver: during a run,
// watch_instruments() wraps the run's instruments by decorators that forward every call
// unchanged and report what it read, set or failed with; while no run has the instruments,
// an IdleMonitor polls them (4 times a second) through the same decorators. The decorators
// add no request of their own, so a run watched this way is the run `bench run` makes,
// request for request and, on the simulated bench, reading for reading.
#include <chrono>
#include <condition_variable>
#include <cstdint>
#include <functional>
#include <mutex>
#include <optional>
#include <string>
#include <thread>
#include <vector>

#include "hb/app/configuration.hpp"
#include "hb/app/instrument_factory.hpp"
#include "hb/instruments/coil_controller.hpp"
#include "hb/instruments/magnetometer.hpp"
#include "hb/instruments/types.hpp"

namespace hb::app {

// The instruments' vocabulary, as an observer hears it.
using instruments::CoilStatus;
using instruments::Identity;
using instruments::MagSample;
using instruments::Vec3;

// The coil controller's fault bits by name, one per bit set ("watchdog", "interlock open");
// empty for none.
std::vector<std::string> coil_fault_names(std::uint16_t faults);

// Told what the watched instruments did, on the thread that called them (the run's, the
// monitor's); it must not call the instruments and should not wait. An instrument's failure
// is told by its message, then passed on unchanged to the caller.
class InstrumentObserver {
 public:
  virtual ~InstrumentObserver() = default;

  virtual void coil_identity(const Identity& id) = 0;
  virtual void coil_status(const CoilStatus& status) = 0;
  virtual void coil_readback(const Vec3& field_nT) = 0;
  virtual void coil_setpoint(const Vec3& setpoint_nT) = 0;
  virtual void coil_output(bool on) = 0;
  virtual void coil_error(const std::string& error) = 0;
  virtual void mag_identity(const Identity& id) = 0;
  virtual void mag_reading(const MagSample& reading) = 0;  // the last of each batch read
  virtual void mag_error(const std::string& error) = 0;
  virtual void power(bool on) = 0;
  virtual void power_error(const std::string& error) = 0;
};

// Replaces the coil controller, the magnetometer and the power switch (when there is one) of
// `set` by decorators that forward every call to them unchanged and tell `observer`, which
// must outlive them. What InstrumentOptions::wrap is for.
void watch_instruments(InstrumentSet& set, InstrumentObserver& observer);

// Watches idle instruments: opens them, identifies them, starts the sensor's stream and then
// reads the sensor and the coil's state about 4 times a second, telling `observer` through
// watch_instruments(). It holds the instrument lease while it runs (so a `bench run` beside it
// is refused while it has the instruments open, and it waits while another process has them).
// stop() closes the instruments and releases the lease; a front end calls it before a run
// takes the instruments over and start() after the run has ended.
class IdleMonitor {
 public:
  struct Options {
    Configuration config;
    std::string db_path;                // the lease is the one beside this database
    std::optional<std::uint64_t> seed;  // the simulated instruments' seed
  };
  // Whether the monitor has the instruments: true once they are open; false with why not
  // (another process has them, they cannot be reached), and with "" once it has stopped.
  using Watching = std::function<void(bool watching, const std::string& why_not)>;

  IdleMonitor(Options options, InstrumentObserver& observer, Watching watching);
  ~IdleMonitor();
  IdleMonitor(const IdleMonitor&) = delete;
  IdleMonitor& operator=(const IdleMonitor&) = delete;

  void start();
  void stop();  // returns once the instruments are closed and the lease released

  static constexpr std::chrono::milliseconds kPollPeriod{250};
  static constexpr std::chrono::milliseconds kRetryPeriod{2000};

 private:
  void loop();
  bool pause(std::chrono::milliseconds d);  // false: stop asked for

  Options options_;
  InstrumentObserver& observer_;
  Watching watching_;
  std::thread thread_;
  std::mutex mutex_;
  std::condition_variable cv_;
  bool stop_ = false;
};

}  // namespace hb::app
