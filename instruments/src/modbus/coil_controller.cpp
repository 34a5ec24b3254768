#include "hb/modbus/coil_controller.hpp"

#include <algorithm>
#include <atomic>
#include <cmath>
#include <condition_variable>
#include <cstdio>
#include <mutex>
#include <optional>
#include <thread>

#include "hb/modbus/decode.hpp"
#include "hb/modbus/packing.hpp"
#include "hb/modbus/register_map.hpp"

namespace hb::modbus {

namespace {

using instruments::InstrumentError;

// A feeder that missed this many writes in a row has left the device's watchdog at risk
// whatever the timing: 3 periods are already 3/4 of the timeout.
constexpr std::uint64_t kPersistentFailures = 3;
constexpr std::chrono::milliseconds kMaxFeedPeriod{250};

std::string number_text(double v) {
  char buf[32];
  std::snprintf(buf, sizeof buf, "%.6g", v);
  return buf;
}

}  // namespace

struct ModbusCoilController::Impl {
  std::shared_ptr<Connection> conn;
  instruments::Clock& clock;
  std::mutex control_mutex;  // the read-modify-writes of HR 6

  std::mutex limit_mutex;
  std::optional<double> limit_nT;
  std::uint64_t limit_generation = 0;

  // Watchdog feeder.
  std::mutex feeder_mutex;
  std::condition_variable feeder_cv;
  bool feeder_stop = false;
  std::thread feeder;
  std::chrono::milliseconds watchdog{0};
  std::atomic<std::uint64_t> heartbeat_failures{0}, heartbeats_sent{0};
  std::uint64_t consecutive_failures = 0;  // feeder thread only
  std::mutex latched_mutex;
  std::optional<std::string> latched_feeder_error;  // thrown once by the next call

  Impl(std::shared_ptr<Connection> c, instruments::Clock& k) : conn(std::move(c)), clock(k) {}

  const std::string& name() const { return conn->instrument(); }

  void check_feeder() {
    std::optional<std::string> err;
    {
      std::lock_guard lock(latched_mutex);
      err.swap(latched_feeder_error);
    }
    if (err) throw InstrumentError(name(), "watchdog heartbeat", *err, false);
  }

  void stop_feeder() {
    {
      std::lock_guard lock(feeder_mutex);
      feeder_stop = true;
    }
    feeder_cv.notify_all();
    if (feeder.joinable()) feeder.join();
    feeder_stop = false;
  }

  void feed_loop(std::chrono::milliseconds period, std::uint16_t first_value) {
    std::uint16_t value = first_value;
    double last_ok_s = clock.now_s();
    std::unique_lock lock(feeder_mutex);
    while (!feeder_cv.wait_for(lock, period, [&] { return feeder_stop; })) {
      lock.unlock();
      ++value;
      try {
        conn->write_register("watchdog heartbeat", addr(Holding::heartbeat), value);
        ++heartbeats_sent;
        consecutive_failures = 0;
        last_ok_s = clock.now_s();
      } catch (const std::exception& e) {
        // Any failure (not only InstrumentError) is counted and surfaced: an exception
        // escaping this thread would terminate the process before the safe state.
        ++heartbeat_failures;
        ++consecutive_failures;
        const double silent_s = clock.now_s() - last_ok_s;
        const double timeout_s = std::chrono::duration<double>(watchdog).count();
        if (consecutive_failures >= kPersistentFailures || silent_s >= timeout_s) {
          std::lock_guard latched(latched_mutex);
          latched_feeder_error = "feeder failed " + std::to_string(consecutive_failures) +
                                 " times in a row, no heartbeat accepted for " +
                                 number_text(silent_s) + " s (watchdog " +
                                 std::to_string(watchdog.count()) +
                                 " ms): the controller may have tripped; last error: " + e.what();
        }
      }
      lock.lock();
    }
  }

  std::vector<std::uint16_t> read_input(const char* op, Input reg, int count) {
    check_feeder();
    return conn->read_input_registers(op, addr(reg), count);
  }

  std::uint16_t read_control(const char* op) {
    return conn->read_holding_registers(op, addr(Holding::control), 1)[0];
  }
};

ModbusCoilController::ModbusCoilController(const Endpoint& endpoint, instruments::Clock& clock,
                                           ConnectionOptions options)
    : ModbusCoilController(std::make_shared<Connection>(endpoint, options), clock) {}

ModbusCoilController::ModbusCoilController(std::shared_ptr<Connection> connection,
                                           instruments::Clock& clock)
    : impl_(std::make_unique<Impl>(std::move(connection), clock)) {}

ModbusCoilController::~ModbusCoilController() { impl_->stop_feeder(); }

instruments::Identity ModbusCoilController::identify() {
  // IR 23-39 in one request: protocol version, model, serial.
  const auto regs = impl_->read_input("identify", Input::protocol_version, kIdentityRegisters);
  const std::uint16_t version = regs[0];
  if (!protocol_supported(version)) {
    throw InstrumentError(impl_->name(), "identify",
                          "IR 23 protocol_version " + protocol_version_text(version) +
                              " is not supported: this driver speaks protocol 1.x",
                          false);
  }
  return decode_identity(regs);
}

double ModbusCoilController::field_limit_nT() {
  impl_->check_feeder();
  std::lock_guard lock(impl_->limit_mutex);
  // generation() changes when the link was re-established, so a restarted device is re-read.
  if (!impl_->limit_nT || impl_->limit_generation != impl_->conn->generation()) {
    const auto regs =
        impl_->conn->read_holding_registers("field_limit_nT", addr(Holding::field_limit_nT), 2);
    impl_->limit_nT = unpack_float32(regs[0], regs[1]);
    impl_->limit_generation = impl_->conn->generation();
  }
  return *impl_->limit_nT;
}

void ModbusCoilController::set_field(const instruments::Vec3& setpoint_nT) {
  const double limit = field_limit_nT();
  static constexpr const char* kAxis[] = {"x", "y", "z"};
  for (std::size_t i = 0; i < 3; ++i) {
    const double v = setpoint_nT[i];
    if (!std::isfinite(v) || std::fabs(v) > limit) {
      throw InstrumentError(impl_->name(), "set_field",
                            std::string("setpoint ") + kAxis[i] + " = " + number_text(v) +
                                " nT is beyond the controller's field limit " + number_text(limit) +
                                " nT (HR 13-14); nothing written",
                            false);
    }
  }
  const Words6 words = pack_vec3_float32(setpoint_nT);
  impl_->conn->write_registers("set_field", addr(Holding::setpoint_nT), words);
}

instruments::Vec3 ModbusCoilController::read_field() {
  return unpack_vec3_float32(impl_->read_input("read_field", Input::field_nT, 6));
}

instruments::Vec3 ModbusCoilController::read_current_A() {
  return unpack_vec3_float32(impl_->read_input("read_current_A", Input::current_A, 6));
}

void ModbusCoilController::set_output(bool enabled) {
  impl_->check_feeder();
  std::lock_guard lock(impl_->control_mutex);
  std::uint16_t control = impl_->read_control("set_output");
  control = static_cast<std::uint16_t>(control & ~kControlFaultReset);
  // Enabling always selects closed-loop field mode: in direct-current mode (bit2, left by
  // someone else) the coils would follow current_setpoint_A, past every field limit checked
  // by set_field().
  control =
      enabled ? static_cast<std::uint16_t>((control | kControlOutputEnable) & ~kControlModeCurrent)
              : static_cast<std::uint16_t>(control & ~kControlOutputEnable);
  try {
    impl_->conn->write_register("set_output", addr(Holding::control), control);
  } catch (const ModbusError& e) {
    if (e.exception_code() != kExceptionDeviceFailure) throw;
    std::string faults;
    try {
      const auto regs = impl_->conn->read_input_registers("set_output", addr(Input::faults), 1);
      faults = instruments::describe_faults(regs[0]);
    } catch (const InstrumentError& again) {
      faults = std::string("unknown (") + again.what() + ")";
    }
    throw InstrumentError(impl_->name(), "set_output",
                          "output enable refused: fault latched or interlock open (faults: " +
                              faults + "; " + e.detail() + ")",
                          false);
  }
}

instruments::CoilStatus ModbusCoilController::status() {
  return decode_status(impl_->read_input("status", Input::status, kStatusRegisters));
}

void ModbusCoilController::reset_faults() {
  impl_->check_feeder();
  std::lock_guard lock(impl_->control_mutex);
  const std::uint16_t control = impl_->read_control("reset_faults");
  impl_->conn->write_register("reset_faults", addr(Holding::control),
                              static_cast<std::uint16_t>(control | kControlFaultReset));
}

void ModbusCoilController::arm_watchdog(std::chrono::milliseconds timeout) {
  impl_->check_feeder();
  if (timeout.count() < 1 || timeout.count() > 65535) {
    throw InstrumentError(
        impl_->name(), "arm_watchdog",
        "timeout " + std::to_string(timeout.count()) + " ms outside 1..65535 ms (HR 7 is a uint16)",
        false);
  }
  impl_->stop_feeder();
  // Continue from the device's counter: only a change feeds the watchdog.
  const std::uint16_t current =
      impl_->conn->read_holding_registers("arm_watchdog", addr(Holding::heartbeat), 1)[0];
  impl_->conn->write_register("arm_watchdog", addr(Holding::watchdog_ms),
                              static_cast<std::uint16_t>(timeout.count()));
  impl_->watchdog = timeout;
  const auto period = std::max(std::chrono::milliseconds{1}, std::min(timeout / 4, kMaxFeedPeriod));
  impl_->feeder = std::thread([this, period, current] { impl_->feed_loop(period, current); });
}

void ModbusCoilController::disarm_watchdog() {
  impl_->stop_feeder();
  impl_->conn->write_register("disarm_watchdog", addr(Holding::watchdog_ms), 0);
  impl_->watchdog = std::chrono::milliseconds{0};
}

std::uint64_t ModbusCoilController::heartbeat_failures() const {
  return impl_->heartbeat_failures.load();
}
std::uint64_t ModbusCoilController::heartbeats_sent() const {
  return impl_->heartbeats_sent.load();
}
std::shared_ptr<Connection> ModbusCoilController::connection() const { return impl_->conn; }

ModbusPowerSwitch::ModbusPowerSwitch(std::shared_ptr<Connection> connection)
    : connection_(std::move(connection)) {}

void ModbusPowerSwitch::set_power(bool on) {
  connection_->write_coil("set_power", addr(Coil::dut_power), on);
}

bool ModbusPowerSwitch::power() {
  return connection_->read_coils("power", addr(Coil::dut_power), 1)[0];
}

}  // namespace hb::modbus
