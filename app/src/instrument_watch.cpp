#include "hb/app/instrument_watch.hpp"

#include <algorithm>
#include <cmath>
#include <exception>
#include <memory>
#include <utility>

#include "hb/app/instrument_lease.hpp"
#include "hb/instruments/power_switch.hpp"

namespace hb::app {

namespace {

using instruments::InstrumentError;

// Tells the observer of an instrument's failure and passes it on unchanged: the caller
// handles it.
template <typename F>
auto noting(InstrumentObserver& observer, void (InstrumentObserver::*note)(const std::string&),
            F&& call) -> decltype(call()) {
  try {
    return call();
  } catch (const InstrumentError& e) {
    (observer.*note)(e.what());
    throw;
  }
}

class WatchedCoil final : public instruments::CoilController {
 public:
  WatchedCoil(std::unique_ptr<instruments::CoilController> inner, InstrumentObserver& observer)
      : inner_(std::move(inner)), observer_(observer) {}
  Identity identify() override {
    auto id = tap([&] { return inner_->identify(); });
    observer_.coil_identity(id);
    return id;
  }
  double field_limit_nT() override {
    return tap([&] { return inner_->field_limit_nT(); });
  }
  void set_field(const Vec3& setpoint_nT) override {
    tap([&] { inner_->set_field(setpoint_nT); });
    observer_.coil_setpoint(setpoint_nT);
  }
  Vec3 read_field() override {
    const auto field = tap([&] { return inner_->read_field(); });
    observer_.coil_readback(field);
    return field;
  }
  Vec3 read_current_A() override {
    return tap([&] { return inner_->read_current_A(); });
  }
  void set_output(bool enabled) override {
    tap([&] { inner_->set_output(enabled); });
    observer_.coil_output(enabled);
  }
  CoilStatus status() override {
    const auto s = tap([&] { return inner_->status(); });
    observer_.coil_status(s);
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
    return noting(observer_, &InstrumentObserver::coil_error, std::forward<F>(call));
  }
  std::unique_ptr<instruments::CoilController> inner_;
  InstrumentObserver& observer_;
};

class WatchedMagnetometer final : public instruments::Magnetometer {
 public:
  WatchedMagnetometer(std::unique_ptr<instruments::Magnetometer> inner,
                      InstrumentObserver& observer)
      : inner_(std::move(inner)), observer_(observer) {}
  Identity identify() override {
    auto id = tap([&] { return inner_->identify(); });
    observer_.mag_identity(id);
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
  // its time grid), and the observer hears of them four times a second.
  std::vector<MagSample> read(std::size_t n, double timeout_s) override {
    const auto quarter = static_cast<std::size_t>(std::max(1.0, std::round(rate_hz_ / 4.0)));
    std::vector<MagSample> out;
    out.reserve(n);
    while (out.size() < n) {
      auto part = tap([&] { return inner_->read(std::min(quarter, n - out.size()), timeout_s); });
      if (!part.empty()) observer_.mag_reading(part.back());
      out.insert(out.end(), part.begin(), part.end());
    }
    return out;
  }
  void power_cycled() override { inner_->power_cycled(); }
  instruments::MagnetometerCounters counters() const override { return inner_->counters(); }

 private:
  template <typename F>
  auto tap(F&& call) -> decltype(call()) {
    return noting(observer_, &InstrumentObserver::mag_error, std::forward<F>(call));
  }
  std::unique_ptr<instruments::Magnetometer> inner_;
  InstrumentObserver& observer_;
  double rate_hz_ = 10.0;
};

class WatchedPower final : public instruments::PowerSwitch {
 public:
  WatchedPower(std::unique_ptr<instruments::PowerSwitch> inner, InstrumentObserver& observer)
      : inner_(std::move(inner)), observer_(observer) {}
  void set_power(bool on) override {
    noting(observer_, &InstrumentObserver::power_error, [&] { inner_->set_power(on); });
    observer_.power(on);
  }
  bool power() override {
    const bool on =
        noting(observer_, &InstrumentObserver::power_error, [&] { return inner_->power(); });
    observer_.power(on);
    return on;
  }

 private:
  std::unique_ptr<instruments::PowerSwitch> inner_;
  InstrumentObserver& observer_;
};

}  // namespace

std::vector<std::string> coil_fault_names(std::uint16_t faults) {
  std::vector<std::string> names;
  if (faults == 0) return names;
  // "watchdog, interlock open" as a list, one name per bit.
  const std::string text = instruments::describe_faults(faults);
  std::size_t start = 0;
  while (start <= text.size()) {
    const auto end = text.find(", ", start);
    names.push_back(text.substr(start, end - start));
    if (end == std::string::npos) break;
    start = end + 2;
  }
  return names;
}

void watch_instruments(InstrumentSet& set, InstrumentObserver& observer) {
  set.coil = std::make_unique<WatchedCoil>(std::move(set.coil), observer);
  set.magnetometer = std::make_unique<WatchedMagnetometer>(std::move(set.magnetometer), observer);
  if (set.power) set.power = std::make_unique<WatchedPower>(std::move(set.power), observer);
}

// --- IdleMonitor ---

IdleMonitor::IdleMonitor(Options options, InstrumentObserver& observer, Watching watching)
    : options_(std::move(options)), observer_(observer), watching_(std::move(watching)) {}

IdleMonitor::~IdleMonitor() { stop(); }

void IdleMonitor::start() {
  std::lock_guard lock(mutex_);
  if (thread_.joinable()) return;
  stop_ = false;
  thread_ = std::thread([this] { loop(); });
}

void IdleMonitor::stop() {
  {
    std::lock_guard lock(mutex_);
    stop_ = true;
  }
  cv_.notify_all();
  if (thread_.joinable()) thread_.join();
}

bool IdleMonitor::pause(std::chrono::milliseconds d) {
  std::unique_lock lock(mutex_);
  return !cv_.wait_for(lock, d, [&] { return stop_; });
}

void IdleMonitor::loop() {
  const bool simulated = options_.config.coil == "sim" && options_.config.magnetometer == "sim";
  std::optional<InstrumentLease> lease;
  std::optional<InstrumentSet> set;
  bool streaming = false;
  auto tell = [this](bool watching, const std::string& why_not) {
    if (watching_) watching_(watching, why_not);
  };
  // Closes the instruments (the sensor's stream stopped first, so whoever comes next finds
  // it quiet) and, with `release`, gives the lease back.
  auto close = [&](bool release) {
    if (set && streaming) {
      try {
        set->magnetometer->stop_stream();
      } catch (const std::exception&) {
        // It is being closed anyway; the next user's driver stops a stream it finds.
      }
    }
    streaming = false;
    set.reset();
    if (release) lease.reset();
  };
  while (true) {
    {
      std::lock_guard lock(mutex_);
      if (stop_) break;
    }
    if (!lease) {
      std::string holder;
      lease =
          InstrumentLease::try_take(options_.db_path, "bench serve: watching the bench", &holder);
      if (!lease) {
        tell(false, "in use by another process (" + holder + ")");
        if (!pause(kRetryPeriod)) break;
        continue;
      }
    }
    try {
      if (!set) {
        InstrumentOptions o;
        o.seed = options_.seed;
        // The in-process simulated bench at real time, so idle readings come as a real
        // sensor's do.
        if (simulated) o.sim_speed = 1.0;
        o.wrap = [this](InstrumentSet& s) { watch_instruments(s, observer_); };
        set.emplace(make_instruments(options_.config, o));
        tell(true, "");
        set->coil->identify();
        if (set->power) set->power->power();
        set->magnetometer->identify();
        set->magnetometer->configure({});  // the sensor's factory rate and format
        set->magnetometer->start_stream();
        streaming = true;
      }
      // About a quarter of a second of readings paces the loop; then the coil's state.
      set->magnetometer->read(static_cast<std::size_t>(
                                  std::max(1.0, instruments::MagnetometerSettings{}.rate_hz / 4.0)),
                              1.0);
      set->coil->status();
      set->coil->read_field();
    } catch (const std::exception& e) {
      // An instrument's own failure was told by its decorator; one that could not even be
      // opened, or anything else, is told here. The lease stays ours while we try again.
      if (!set || !dynamic_cast<const InstrumentError*>(&e))
        tell(false, std::string("cannot reach the instruments: ") + e.what());
      close(false);
      if (!pause(kRetryPeriod)) break;
    }
  }
  close(true);
  tell(false, "");
}

}  // namespace hb::app
