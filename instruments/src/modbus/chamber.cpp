#include "hb/modbus/chamber.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <mutex>
#include <optional>

#include "hb/modbus/chamber_map.hpp"
#include "hb/modbus/packing.hpp"
#include "hb/modbus/register_map.hpp"

namespace hb::modbus {

namespace {

using instruments::InstrumentError;

constexpr int kStatusRegisters =
    addr(chamber::Input::server_heartbeat) + 1 - addr(chamber::Input::status);
constexpr int kIdentityRegisters =
    addr(chamber::Input::serial) + kStringRegisters - addr(chamber::Input::protocol_version);

std::string number_text(double v) {
  char buf[32];
  std::snprintf(buf, sizeof buf, "%.6g", v);
  return buf;
}

std::string version_text(std::uint16_t v) {
  return std::to_string(v >> 8) + "." + std::to_string(v & 0xFFu);
}

float float_at(const std::vector<std::uint16_t>& regs, int at) {
  return unpack_float32(regs[static_cast<std::size_t>(at)], regs[static_cast<std::size_t>(at) + 1]);
}

}  // namespace

struct ModbusChamber::Impl {
  std::shared_ptr<Connection> conn;
  instruments::TemperatureRange limits;
  std::mutex mutex;  // the cached range and the read-modify-writes of HR 4
  std::optional<instruments::TemperatureRange> range;
  std::uint64_t range_generation = 0;

  const std::string& name() const { return conn->instrument(); }

  void write_float(const char* op, chamber::Holding reg, double value) {
    const Words2 w = pack_float32(static_cast<float>(value));
    conn->write_registers(op, addr(reg), w);
  }

  std::uint16_t read_control(const char* op) {
    return conn->read_holding_registers(op, addr(chamber::Holding::control), 1)[0];
  }
};

ModbusChamber::ModbusChamber(const Endpoint& endpoint, instruments::TemperatureRange limits,
                             ConnectionOptions options)
    : ModbusChamber(std::make_shared<Connection>(endpoint, options, "chamber"), limits) {}

ModbusChamber::ModbusChamber(std::shared_ptr<Connection> connection,
                             instruments::TemperatureRange limits)
    : impl_(std::make_unique<Impl>()) {
  impl_->conn = std::move(connection);
  impl_->limits = limits;
}

ModbusChamber::~ModbusChamber() = default;

instruments::Identity ModbusChamber::identify() {
  const auto regs = impl_->conn->read_input_registers(
      "identify", addr(chamber::Input::protocol_version), kIdentityRegisters);
  if ((regs[0] >> 8) != chamber::kProtocolMajor)
    throw InstrumentError(impl_->name(), "identify",
                          "IR 9 protocol_version " + version_text(regs[0]) +
                              " is not supported: this driver speaks protocol 1.x",
                          false);
  const std::span<const std::uint16_t> all(regs);
  const auto at = [&](chamber::Input r) {
    return all.subspan(static_cast<std::size_t>(addr(r) - addr(chamber::Input::protocol_version)),
                       kStringRegisters);
  };
  return {unpack_string16(at(chamber::Input::model)), unpack_string16(at(chamber::Input::serial)),
          "protocol " + version_text(regs[0])};
}

instruments::TemperatureRange ModbusChamber::setpoint_range_C() {
  std::lock_guard lock(impl_->mutex);
  // A reconnect may be to a restarted (or another) controller: its range is read again.
  if (!impl_->range || impl_->range_generation != impl_->conn->generation()) {
    const auto regs = impl_->conn->read_holding_registers(
        "setpoint_range_C", addr(chamber::Holding::setpoint_low_C), 4);
    const instruments::TemperatureRange device{float_at(regs, 0), float_at(regs, 2)};
    impl_->range = instruments::TemperatureRange{std::max(device.min_C, impl_->limits.min_C),
                                                 std::min(device.max_C, impl_->limits.max_C)};
    impl_->range_generation = impl_->conn->generation();
  }
  return *impl_->range;
}

void ModbusChamber::set_setpoint_C(double setpoint_C) {
  const auto range = setpoint_range_C();
  if (!std::isfinite(setpoint_C) || !range.contains(setpoint_C))
    throw InstrumentError(impl_->name(), "set_setpoint_C",
                          "setpoint " + number_text(setpoint_C) + " °C is outside " +
                              number_text(range.min_C) + ".." + number_text(range.max_C) +
                              " °C (the chamber's range within the DUT's); nothing written",
                          false);
  impl_->write_float("set_setpoint_C", chamber::Holding::setpoint_C, setpoint_C);
}

double ModbusChamber::setpoint_C() {
  const auto regs =
      impl_->conn->read_holding_registers("setpoint_C", addr(chamber::Holding::setpoint_C), 2);
  return float_at(regs, 0);
}

void ModbusChamber::set_ramp_rate_C_per_min(double rate_C_per_min) {
  if (!std::isfinite(rate_C_per_min) || rate_C_per_min < 0.0)
    throw InstrumentError(impl_->name(), "set_ramp_rate_C_per_min",
                          "ramp rate " + number_text(rate_C_per_min) +
                              " °C/min must be >= 0 (0 steps); nothing written",
                          false);
  impl_->write_float("set_ramp_rate_C_per_min", chamber::Holding::ramp_rate_C_per_min,
                     rate_C_per_min);
}

instruments::ChamberReading ModbusChamber::read_temperature() {
  const auto regs =
      impl_->conn->read_input_registers("read_temperature", addr(chamber::Input::air_C), 6);
  return {float_at(regs, 0), float_at(regs, 2), float_at(regs, 4)};
}

void ModbusChamber::set_running(bool running) {
  std::lock_guard lock(impl_->mutex);
  std::uint16_t control = impl_->read_control("set_running");
  control = static_cast<std::uint16_t>(control & ~chamber::kControlAlarmReset);
  control = running ? static_cast<std::uint16_t>(control | chamber::kControlRun)
                    : static_cast<std::uint16_t>(control & ~chamber::kControlRun);
  try {
    impl_->conn->write_register("set_running", addr(chamber::Holding::control), control);
  } catch (const ModbusError& e) {
    if (e.exception_code() != kExceptionDeviceFailure) throw;
    std::string alarms;
    try {
      const auto regs =
          impl_->conn->read_input_registers("set_running", addr(chamber::Input::alarms), 1);
      alarms = instruments::describe_chamber_alarms(regs[0]);
    } catch (const InstrumentError& again) {
      alarms = std::string("unknown (") + again.what() + ")";
    }
    throw InstrumentError(
        impl_->name(), "set_running",
        "run refused: an alarm is latched (alarms: " + alarms + "; " + e.detail() + ")", false);
  }
}

instruments::ChamberStatus ModbusChamber::status() {
  const auto regs =
      impl_->conn->read_input_registers("status", addr(chamber::Input::status), kStatusRegisters);
  instruments::ChamberStatus s;
  s.running = (regs[0] & chamber::kStatusRunning) != 0;
  s.ramping = (regs[0] & chamber::kStatusRamping) != 0;
  s.at_setpoint = (regs[0] & chamber::kStatusAtSetpoint) != 0;
  s.any_alarm = (regs[0] & chamber::kStatusAnyAlarm) != 0;
  s.alarms = regs[1];
  s.server_heartbeat = regs[2];
  return s;
}

void ModbusChamber::reset_alarms() {
  std::lock_guard lock(impl_->mutex);
  const std::uint16_t control = impl_->read_control("reset_alarms");
  impl_->conn->write_register("reset_alarms", addr(chamber::Holding::control),
                              static_cast<std::uint16_t>(control | chamber::kControlAlarmReset));
}

std::shared_ptr<Connection> ModbusChamber::connection() const { return impl_->conn; }

}  // namespace hb::modbus
