#pragma once
// What the station's Bench panel shows: the instruments' identity and connection, the coil
// controller's output, interlock and faults, its readback and setpoint, and the sensor's
// latest reading. The application tells it what the instruments did (app::InstrumentObserver):
// while no run has the instruments its idle monitor polls them (4 times a second); during a
// run the run's own instruments are wrapped by decorators that forward every call unchanged
// (app::watch_instruments). The station adds no request of its own to a run, so a run from
// the page is the run `bench run` makes, request for request and, on the simulated bench,
// reading for reading.
#include <chrono>
#include <mutex>
#include <optional>
#include <string>

#include <nlohmann/json.hpp>

#include "event_hub.hpp"
#include "hb/app/configuration.hpp"
#include "hb/app/instrument_watch.hpp"

namespace hb::server {

class InstrumentView final : public app::InstrumentObserver {
 public:
  // `config` names the instruments (shown with the panel); updates are published on `hub`
  // as `bench` events, at most every kPublishPeriod.
  InstrumentView(const app::Configuration& config, EventHub& hub);

  static constexpr std::chrono::milliseconds kPublishPeriod{200};

  // Who is talking to the instruments: "monitor" (idle), "run", or "none" (with why).
  void set_source(const std::string& source, const std::string& note = "");

  void coil_identity(const app::Identity& id) override;
  void coil_status(const app::CoilStatus& s) override;
  void coil_readback(const app::Vec3& field_nT) override;
  void coil_setpoint(const app::Vec3& setpoint_nT) override;
  void coil_output(bool on) override;
  void coil_error(const std::string& error) override;
  void mag_identity(const app::Identity& id) override;
  void mag_reading(const app::MagSample& m) override;
  void mag_error(const std::string& error) override;
  void power(bool on) override;
  void power_error(const std::string& error) override;

  // The sensor's serial as it last identified itself (the page prefills the DUT serial).
  std::optional<std::string> sensor_serial() const;
  nlohmann::json to_json() const;

 private:
  // Noted as a time, written as text only when shown: the run notes thousands a second on
  // the virtual clock.
  using Time = std::chrono::system_clock::time_point;
  struct Part {
    bool connected = false;
    std::optional<app::Identity> identity;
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
  std::optional<app::CoilStatus> status_;
  std::optional<app::Vec3> readback_, setpoint_;
  std::optional<Time> readback_at_;
  std::optional<bool> output_;
  std::optional<app::MagSample> reading_;
  std::optional<Time> reading_at_;
  std::optional<bool> power_;
  std::string power_error_;
  std::chrono::steady_clock::time_point last_publish_{};
};

}  // namespace hb::server
