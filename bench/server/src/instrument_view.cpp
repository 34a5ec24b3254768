#include "instrument_view.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <ctime>
#include <utility>

#include "hb/app/instrument_lease.hpp"
#include "hb/instruments/clock.hpp"

namespace hb::server {

namespace {

using instruments::InstrumentError;
using nlohmann::json;

json vec(const instruments::Vec3& v) { return json::array({v[0], v[1], v[2]}); }

// ISO 8601 UTC with milliseconds, as every time of the API; null when never.
json iso(const std::optional<std::chrono::system_clock::time_point>& t) {
  if (!t) return nullptr;
  return instruments::iso_utc(*t);
}

json identity_json(const std::optional<instruments::Identity>& id) {
  if (!id) return nullptr;
  return {{"model", id->model}, {"serial", id->serial}, {"firmware", id->firmware}};
}

// Notes an instrument's failure on the panel and passes it on unchanged: the run handles it.
template <typename F>
auto noting(InstrumentView& view, void (InstrumentView::*note)(const std::string&), F&& call)
    -> decltype(call()) {
  try {
    return call();
  } catch (const InstrumentError& e) {
    (view.*note)(e.what());
    throw;
  }
}

class TapCoil final : public instruments::CoilController {
 public:
  TapCoil(std::unique_ptr<instruments::CoilController> inner, InstrumentView& view)
      : inner_(std::move(inner)), view_(view) {}
  instruments::Identity identify() override {
    auto id = tap([&] { return inner_->identify(); });
    view_.coil_identity(id);
    return id;
  }
  double field_limit_nT() override {
    return tap([&] { return inner_->field_limit_nT(); });
  }
  void set_field(const instruments::Vec3& setpoint_nT) override {
    tap([&] { inner_->set_field(setpoint_nT); });
    view_.coil_setpoint(setpoint_nT);
  }
  instruments::Vec3 read_field() override {
    const auto field = tap([&] { return inner_->read_field(); });
    view_.coil_readback(field);
    return field;
  }
  instruments::Vec3 read_current_A() override {
    return tap([&] { return inner_->read_current_A(); });
  }
  void set_output(bool enabled) override {
    tap([&] { inner_->set_output(enabled); });
    view_.coil_output(enabled);
  }
  instruments::CoilStatus status() override {
    const auto s = tap([&] { return inner_->status(); });
    view_.coil_status(s);
    return s;
  }
  void reset_faults() override {
    tap([&] { inner_->reset_faults(); });
  }
  void arm_watchdog(std::chrono::milliseconds timeout) override {
    tap([&] { inner_->arm_watchdog(timeout); });
  }
  void disarm_watchdog() override {
    tap([&] { inner_->disarm_watchdog(); });
  }

 private:
  template <typename F>
  auto tap(F&& call) -> decltype(call()) {
    return noting(view_, &InstrumentView::coil_error, std::forward<F>(call));
  }
  std::unique_ptr<instruments::CoilController> inner_;
  InstrumentView& view_;
};

class TapMagnetometer final : public instruments::Magnetometer {
 public:
  TapMagnetometer(std::unique_ptr<instruments::Magnetometer> inner, InstrumentView& view)
      : inner_(std::move(inner)), view_(view) {}
  instruments::Identity identify() override {
    auto id = tap([&] { return inner_->identify(); });
    view_.mag_identity(id);
    return id;
  }
  void configure(const instruments::MagnetometerSettings& settings) override {
    tap([&] { inner_->configure(settings); });
    rate_hz_ = settings.rate_hz;
  }
  void start_stream() override {
    tap([&] { inner_->start_stream(); });
  }
  void stop_stream() override {
    tap([&] { inner_->stop_stream(); });
  }
  // The run reads about a second of readings at a time; asked in quarters, the sensor hands
  // out the same readings in the same order (a driver queues them, the simulated sensor keeps
  // its time grid), and the panel sees them four times a second.
  std::vector<instruments::MagSample> read(std::size_t n, double timeout_s) override {
    const auto quarter = static_cast<std::size_t>(std::max(1.0, std::round(rate_hz_ / 4.0)));
    std::vector<instruments::MagSample> out;
    out.reserve(n);
    while (out.size() < n) {
      auto part = tap([&] { return inner_->read(std::min(quarter, n - out.size()), timeout_s); });
      if (!part.empty()) view_.mag_reading(part.back());
      out.insert(out.end(), part.begin(), part.end());
    }
    return out;
  }
  void power_cycled() override { inner_->power_cycled(); }
  instruments::MagnetometerCounters counters() const override { return inner_->counters(); }

 private:
  template <typename F>
  auto tap(F&& call) -> decltype(call()) {
    return noting(view_, &InstrumentView::mag_error, std::forward<F>(call));
  }
  std::unique_ptr<instruments::Magnetometer> inner_;
  InstrumentView& view_;
  double rate_hz_ = 10.0;
};

class TapPower final : public instruments::PowerSwitch {
 public:
  TapPower(std::unique_ptr<instruments::PowerSwitch> inner, InstrumentView& view)
      : inner_(std::move(inner)), view_(view) {}
  void set_power(bool on) override {
    noting(view_, &InstrumentView::power_error, [&] { inner_->set_power(on); });
    view_.power(on);
  }
  bool power() override {
    const bool on = noting(view_, &InstrumentView::power_error, [&] { return inner_->power(); });
    view_.power(on);
    return on;
  }

 private:
  std::unique_ptr<instruments::PowerSwitch> inner_;
  InstrumentView& view_;
};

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

void InstrumentView::coil_identity(const instruments::Identity& id) {
  std::unique_lock lock(mutex_);
  coil_.identity = id;
  coil_.connected = true;
  coil_.error.clear();
  coil_.updated_at = std::chrono::system_clock::now();
  changed(lock);
}

void InstrumentView::coil_status(const instruments::CoilStatus& s) {
  std::unique_lock lock(mutex_);
  status_ = s;
  output_ = s.output_on;
  coil_.connected = true;
  coil_.error.clear();
  coil_.updated_at = std::chrono::system_clock::now();
  changed(lock);
}

void InstrumentView::coil_readback(const instruments::Vec3& field_nT) {
  std::unique_lock lock(mutex_);
  readback_ = field_nT;
  readback_at_ = std::chrono::system_clock::now();
  coil_.connected = true;
  coil_.error.clear();
  coil_.updated_at = readback_at_;
  changed(lock);
}

void InstrumentView::coil_setpoint(const instruments::Vec3& setpoint_nT) {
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

void InstrumentView::mag_identity(const instruments::Identity& id) {
  std::unique_lock lock(mutex_);
  mag_.identity = id;
  mag_.connected = true;
  mag_.error.clear();
  mag_.updated_at = std::chrono::system_clock::now();
  changed(lock);
}

void InstrumentView::mag_reading(const instruments::MagSample& m) {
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
    json faults = json::array();
    if (status_->faults != 0) {
      // "watchdog, interlock open" as the list the page shows one by one.
      const std::string text = instruments::describe_faults(status_->faults);
      std::size_t start = 0;
      while (start <= text.size()) {
        const auto end = text.find(", ", start);
        faults.push_back(text.substr(start, end - start));
        if (end == std::string::npos) break;
        start = end + 2;
      }
    }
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

void InstrumentView::wrap(app::InstrumentSet& b) {
  b.coil = std::make_unique<TapCoil>(std::move(b.coil), *this);
  b.magnetometer = std::make_unique<TapMagnetometer>(std::move(b.magnetometer), *this);
  if (b.power) b.power = std::make_unique<TapPower>(std::move(b.power), *this);
}

// --- BenchMonitor ---

BenchMonitor::BenchMonitor(Options options, InstrumentView& view)
    : options_(std::move(options)), view_(view) {}

BenchMonitor::~BenchMonitor() { stop(); }

void BenchMonitor::start() {
  std::lock_guard lock(mutex_);
  if (thread_.joinable()) return;
  stop_ = false;
  thread_ = std::thread([this] { loop(); });
}

void BenchMonitor::stop() {
  {
    std::lock_guard lock(mutex_);
    stop_ = true;
  }
  cv_.notify_all();
  if (thread_.joinable()) thread_.join();
}

bool BenchMonitor::pause(std::chrono::milliseconds d) {
  std::unique_lock lock(mutex_);
  return !cv_.wait_for(lock, d, [&] { return stop_; });
}

void BenchMonitor::loop() {
  const bool simulated = options_.config.coil == "sim" && options_.config.magnetometer == "sim";
  std::optional<app::InstrumentLease> lease;
  std::optional<app::InstrumentSet> bench;
  bool streaming = false;
  // Closes the instruments (the sensor's stream stopped first, so whoever comes next finds
  // it quiet) and, with `release`, gives the bench back.
  auto close = [&](bool release) {
    if (bench && streaming) {
      try {
        bench->magnetometer->stop_stream();
      } catch (const std::exception&) {
        // It is being closed anyway; the next user's driver stops a stream it finds.
      }
    }
    streaming = false;
    bench.reset();
    if (release) lease.reset();
  };
  while (true) {
    {
      std::lock_guard lock(mutex_);
      if (stop_) break;
    }
    if (!lease) {
      std::string holder;
      lease = app::InstrumentLease::try_take(options_.db_path, "bench serve: watching the bench",
                                             &holder);
      if (!lease) {
        view_.set_source("none", "in use by another process (" + holder + ")");
        if (!pause(kRetryPeriod)) break;
        continue;
      }
    }
    try {
      if (!bench) {
        app::InstrumentOptions o;
        o.seed = options_.seed;
        // The in-process bench at real time, so an idle bench's readings come as a real one's.
        if (simulated) o.sim_speed = 1.0;
        o.wrap = [this](app::InstrumentSet& b) { view_.wrap(b); };
        bench.emplace(app::make_instruments(options_.config, o));
        view_.set_source("monitor");
        bench->coil->identify();
        if (bench->power) bench->power->power();
        bench->magnetometer->identify();
        bench->magnetometer->configure({});  // the sensor's factory rate and format
        bench->magnetometer->start_stream();
        streaming = true;
      }
      // About a quarter of a second of readings paces the loop; then the coil's state.
      bench->magnetometer->read(static_cast<std::size_t>(std::max(
                                    1.0, instruments::MagnetometerSettings{}.rate_hz / 4.0)),
                                1.0);
      bench->coil->status();
      bench->coil->read_field();
    } catch (const std::exception& e) {
      // An instrument's own failure was noted by its view; one that could not even be opened,
      // or anything else, is shown here. The bench stays ours (the lease) while we try again.
      if (!bench || !dynamic_cast<const InstrumentError*>(&e))
        view_.set_source("none", std::string("cannot reach the instruments: ") + e.what());
      close(false);
      if (!pause(kRetryPeriod)) break;
    }
  }
  close(true);
  view_.set_source("none", "");
}

}  // namespace hb::server
