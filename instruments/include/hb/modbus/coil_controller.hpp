#pragma once
// The VMS-12-style coil controller over Modbus (docs/protocols/coil-controller-modbus.md) and its
// DUT power relay (coil 0), on one shared Connection.
#include <chrono>
#include <cstdint>
#include <memory>

#include "hb/instruments/clock.hpp"
#include "hb/instruments/coil_controller.hpp"
#include "hb/instruments/power_switch.hpp"
#include "hb/modbus/connection.hpp"

namespace hb::modbus {

class ModbusCoilController final : public instruments::CoilController {
 public:
  ModbusCoilController(const Endpoint& endpoint, instruments::Clock& clock,
                       ConnectionOptions options = {});
  // Shares `connection`, e.g. with a ModbusPowerSwitch. The feeder thread reads `clock`, so
  // it must be safe to read from another thread (the real clock is).
  ModbusCoilController(std::shared_ptr<Connection> connection, instruments::Clock& clock);
  // Stops the feeder thread but leaves the device's watchdog armed: a host that goes away
  // without disarming ends in zero field, which is the point of the watchdog.
  ~ModbusCoilController() override;

  // Reads IR 23-39. Refuses a protocol major version other than 1.
  instruments::Identity identify() override;
  // HR 13-14, read once per connection (re-read after a reconnect).
  double field_limit_nT() override;
  // Checks finiteness and the limit before anything is written, then one FC16 of HR 0-5.
  void set_field(const instruments::Vec3& setpoint_nT) override;
  instruments::Vec3 read_field() override;      // IR 0-5
  instruments::Vec3 read_current_A() override;  // IR 6-11
  // Read-modify-write of HR 6 bit0. Exception 04 becomes "output enable refused: ...".
  void set_output(bool enabled) override;
  instruments::CoilStatus status() override;  // IR 18-20
  void reset_faults() override;               // HR 6 with bit1 set, bit0 kept
  // Writes HR 7 and feeds HR 8 from a thread every min(timeout / 4, 250 ms). Timeout must be
  // 1..65535 ms (HR 7 is a uint16).
  void arm_watchdog(std::chrono::milliseconds timeout) override;
  void disarm_watchdog() override;  // stops the feeder, then writes HR 7 = 0

  // Heartbeat writes that failed, since construction. When the feeder has failed for a whole
  // watchdog period (or 3 times in a row) the next call on this controller (other than
  // disarm_watchdog) throws once, saying so.
  std::uint64_t heartbeat_failures() const;
  std::uint64_t heartbeats_sent() const;
  std::shared_ptr<Connection> connection() const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

// Coil 0 of the controller: the DUT's switched supply.
class ModbusPowerSwitch final : public instruments::PowerSwitch {
 public:
  explicit ModbusPowerSwitch(std::shared_ptr<Connection> connection);
  void set_power(bool on) override;  // FC05 coil 0
  bool power() override;             // FC01 coil 0

 private:
  std::shared_ptr<Connection> connection_;
};

}  // namespace hb::modbus
