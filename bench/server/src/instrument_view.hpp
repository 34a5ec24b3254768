#pragma once
// What the station's Bench panel shows: the instruments' identity and connection, the coil
// controller's output, interlock and faults, its readback and setpoint, and the sensor's
// latest reading. Two sources feed it: while the bench is idle a monitor thread polls the
// instruments (4 times a second); during a run the run's own instruments are wrapped by
// views that forward every call unchanged and note what it read. The station adds no request
// of its own to a run, so a run from the page is the run `bench run` makes, request for
// request and, on the simulated bench, reading for reading.
#include <atomic>
#include <chrono>
#include <condition_variable>
#include <mutex>
#include <optional>
#include <string>
#include <thread>

#include <nlohmann/json.hpp>

#include "event_hub.hpp"
#include "hb/app/configuration.hpp"
#include "hb/app/instrument_factory.hpp"
#include "hb/instruments/coil_controller.hpp"
#include "hb/instruments/magnetometer.hpp"

namespace hb::server {

class InstrumentView {
 public:
  // `config` names the instruments (shown with the panel); updates are published on `hub`
  // as `bench` events, at most every kPublishPeriod.
  InstrumentView(const app::Configuration& config, EventHub& hub);

  static constexpr std::chrono::milliseconds kPublishPeriod{200};

  // Who is talking to the instruments: "monitor" (idle), "run", or "none" (with why).
  void set_source(const std::string& source, const std::string& note = "");

  void coil_identity(const instruments::Identity& id);
  void coil_status(const instruments::CoilStatus& s);
  void coil_readback(const instruments::Vec3& field_nT);
  void coil_setpoint(const instruments::Vec3& setpoint_nT);
  void coil_output(bool on);
  void coil_error(const std::string& error);
  void mag_identity(const instruments::Identity& id);
  void mag_reading(const instruments::MagSample& m);
  void mag_error(const std::string& error);
  void power(bool on);
  void power_error(const std::string& error);

  // The sensor's serial as it last identified itself (the page prefills the DUT serial).
  std::optional<std::string> sensor_serial() const;
  nlohmann::json to_json() const;

  // Replaces a run's instruments by views that forward to them and note what they read.
  void wrap(app::InstrumentSet& instruments);

 private:
  // Noted as a time, written as text only when shown: the run notes thousands a second on
  // the virtual clock.
  using Time = std::chrono::system_clock::time_point;
  struct Part {
    bool connected = false;
    std::optional<instruments::Identity> identity;
    std::string error;
    std::optional<Time> updated_at;
  };
  void changed(std::unique_lock<std::mutex>& lock);
  nlohmann::json to_json_locked() const;

  EventHub& hub_;
  mutable std::mutex mutex_;
  std::string coil_uri_, mag_uri_, power_kind_;
  std::string source_ = "none";
  std::string note_;
  Part coil_, mag_;
  std::optional<instruments::CoilStatus> status_;
  std::optional<instruments::Vec3> readback_, setpoint_;
  std::optional<Time> readback_at_;
  std::optional<bool> output_;
  std::optional<instruments::MagSample> reading_;
  std::optional<Time> reading_at_;
  std::optional<bool> power_;
  std::string power_error_;
  std::chrono::steady_clock::time_point last_publish_{};
};

// Polls an idle bench for the panel, holding the bench's lease (so a `bench run` beside the
// station is refused while the station has the instruments open, and the station waits while
// another process runs the bench). stop() closes the instruments and releases the lease; the
// station calls it before a run takes the bench over and start() after the run has ended.
class BenchMonitor {
 public:
  struct Options {
    app::Configuration config;
    std::string db_path;
    std::optional<std::uint64_t> seed;
  };
  BenchMonitor(Options options, InstrumentView& view);
  ~BenchMonitor();
  BenchMonitor(const BenchMonitor&) = delete;
  BenchMonitor& operator=(const BenchMonitor&) = delete;

  void start();
  void stop();  // returns once the instruments are closed and the lease released

  static constexpr std::chrono::milliseconds kPollPeriod{250};
  static constexpr std::chrono::milliseconds kRetryPeriod{2000};

 private:
  void loop();
  bool pause(std::chrono::milliseconds d);  // false: stop asked for

  Options options_;
  InstrumentView& view_;
  std::thread thread_;
  std::mutex mutex_;
  std::condition_variable cv_;
  bool stop_ = false;
};

}  // namespace hb::server
