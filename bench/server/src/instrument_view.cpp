#include "instrument_view.hpp"

#include "hb/app/files.hpp"

namespace hb::server {

namespace {

using nlohmann::json;

json vec(const app::Vec3& v) { return json::array({v[0], v[1], v[2]}); }

// ISO 8601 UTC with milliseconds, as every time of the API; null when never.
json iso(const std::optional<std::chrono::system_clock::time_point>& t) {
  if (!t) return nullptr;
  return app::iso_utc(*t);
}

json identity_json(const std::optional<app::Identity>& id) {
  if (!id) return nullptr;
  return {{"model", id->model}, {"serial", id->serial}, {"firmware", id->firmware}};
}

}  // namespace

// --- InstrumentView ---

InstrumentView::InstrumentView(const app::Configuration& config, EventHub& hub)
    : hub_(hub), coil_uri_(config.coil), mag_uri_(config.magnetometer), power_kind_(config.power) {}

void InstrumentView::changed(std::unique_lock<std::mutex>& lock) {
  // Throttled: the run may note a reading many times a second (or thousands, on the virtual
  // clock); a page needs a few updates a second.
  const auto now = std::chrono::steady_clock::now();
  if (now - last_publish_ < kPublishPeriod) return;
  last_publish_ = now;
  json j = to_json_locked();
  lock.unlock();
  hub_.publish("bench", j, Delivery::latest);
}

void InstrumentView::set_source(const std::string& source, const std::string& note) {
  std::unique_lock lock(mutex_);
  source_ = source;
  note_ = note;
  // A change of hands is shown at once, whatever the throttle says.
  last_publish_ = {};
  changed(lock);
}

void InstrumentView::coil_identity(const app::Identity& id) {
  std::unique_lock lock(mutex_);
  coil_.identity = id;
  coil_.connected = true;
  coil_.error.clear();
  coil_.updated_at = std::chrono::system_clock::now();
  changed(lock);
}

void InstrumentView::coil_status(const app::CoilStatus& s) {
  std::unique_lock lock(mutex_);
  status_ = s;
  output_ = s.output_on;
  coil_.connected = true;
  coil_.error.clear();
  coil_.updated_at = std::chrono::system_clock::now();
  changed(lock);
}

void InstrumentView::coil_readback(const app::Vec3& field_nT) {
  std::unique_lock lock(mutex_);
  readback_ = field_nT;
  readback_at_ = std::chrono::system_clock::now();
  coil_.connected = true;
  coil_.error.clear();
  coil_.updated_at = readback_at_;
  changed(lock);
}

void InstrumentView::coil_setpoint(const app::Vec3& setpoint_nT) {
  std::unique_lock lock(mutex_);
  setpoint_ = setpoint_nT;
  changed(lock);
}

void InstrumentView::coil_output(bool on) {
  std::unique_lock lock(mutex_);
  output_ = on;
  changed(lock);
}

void InstrumentView::coil_error(const std::string& error) {
  std::unique_lock lock(mutex_);
  coil_.connected = false;
  coil_.error = error;
  coil_.updated_at = std::chrono::system_clock::now();
  last_publish_ = {};
  changed(lock);
}

void InstrumentView::mag_identity(const app::Identity& id) {
  std::unique_lock lock(mutex_);
  mag_.identity = id;
  mag_.connected = true;
  mag_.error.clear();
  mag_.updated_at = std::chrono::system_clock::now();
  changed(lock);
}

void InstrumentView::mag_reading(const app::MagSample& m) {
  std::unique_lock lock(mutex_);
  reading_ = m;
  reading_at_ = std::chrono::system_clock::now();
  mag_.connected = true;
  mag_.error.clear();
  mag_.updated_at = reading_at_;
  changed(lock);
}

void InstrumentView::mag_error(const std::string& error) {
  std::unique_lock lock(mutex_);
  mag_.connected = false;
  mag_.error = error;
  mag_.updated_at = std::chrono::system_clock::now();
  last_publish_ = {};
  changed(lock);
}

void InstrumentView::power(bool on) {
  std::unique_lock lock(mutex_);
  power_ = on;
  power_error_.clear();
  changed(lock);
}

void InstrumentView::power_error(const std::string& error) {
  std::unique_lock lock(mutex_);
  power_error_ = error;
  changed(lock);
}

std::optional<std::string> InstrumentView::sensor_serial() const {
  std::lock_guard lock(mutex_);
  if (!mag_.identity) return std::nullopt;
  return mag_.identity->serial;
}

json InstrumentView::to_json() const {
  std::lock_guard lock(mutex_);
  return to_json_locked();
}

json InstrumentView::to_json_locked() const {
  json coil = {{"uri", coil_uri_},
               {"connected", coil_.connected},
               {"identity", identity_json(coil_.identity)},
               {"error", coil_.error.empty() ? json(nullptr) : json(coil_.error)},
               {"updated_at", iso(coil_.updated_at)},
               {"output_on", output_ ? json(*output_) : json(nullptr)},
               {"readback_nT", readback_ ? vec(*readback_) : json(nullptr)},
               {"readback_at", iso(readback_at_)},
               {"setpoint_nT", setpoint_ ? vec(*setpoint_) : json(nullptr)}};
  if (status_) {
    coil["interlock_ok"] = status_->interlock_ok;
    coil["settled"] = status_->settled;
    coil["ramping"] = status_->ramping;
    coil["remote"] = status_->remote;
    coil["fault_bits"] = status_->faults;
    // The list the page shows one by one.
    json faults = json::array();
    for (const auto& name : app::coil_fault_names(status_->faults)) faults.push_back(name);
    coil["faults"] = faults;
  } else {
    coil["interlock_ok"] = nullptr;
    coil["faults"] = nullptr;
  }
  json mag = {{"uri", mag_uri_},
              {"connected", mag_.connected},
              {"identity", identity_json(mag_.identity)},
              {"error", mag_.error.empty() ? json(nullptr) : json(mag_.error)},
              {"updated_at", iso(mag_.updated_at)},
              {"reading_nT", reading_ ? vec(reading_->field_nT) : json(nullptr)},
              {"reading_valid", reading_ ? json(reading_->valid) : json(nullptr)},
              {"reading_at", iso(reading_at_)}};
  json power = {{"kind", power_kind_},
                {"on", power_ ? json(*power_) : json(nullptr)},
                {"error", power_error_.empty() ? json(nullptr) : json(power_error_)}};
  return {{"source", source_},
          {"note", note_.empty() ? json(nullptr) : json(note_)},
          {"coil", coil},
          {"magnetometer", mag},
          {"power", power}};
}

}  // namespace hb::server
