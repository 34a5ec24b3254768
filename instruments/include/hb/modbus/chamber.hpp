#pragma once
// A temperature chamber's controller over Modbus (docs/protocols/chamber-modbus.md), on its own
// Connection: the coil controller's transport, retries and error kinds (connection.hpp).
#include <memory>

#include "hb/instruments/chamber.hpp"
#include "hb/modbus/connection.hpp"

namespace hb::modbus {

class ModbusChamber final : public instruments::Chamber {
 public:
  // `limits` narrows the controller's own setpoint range (the DUT's operating range).
  ModbusChamber(const Endpoint& endpoint, instruments::TemperatureRange limits,
                ConnectionOptions options = {});
  ModbusChamber(std::shared_ptr<Connection> connection, instruments::TemperatureRange limits);
  ~ModbusChamber() override;

  // IR 9-25. Refuses a protocol major version other than 1.
  instruments::Identity identify() override;
  // HR 7-10 (read once per connection) intersected with the limits.
  instruments::TemperatureRange setpoint_range_C() override;
  // Checks finiteness and the range before anything is written, then one FC16 of HR 0-1.
  void set_setpoint_C(double setpoint_C) override;
  double setpoint_C() override;                                  // HR 0-1
  void set_ramp_rate_C_per_min(double rate_C_per_min) override;  // FC16 HR 2-3, >= 0
  instruments::ChamberReading read_temperature() override;       // IR 0-5
  // Read-modify-write of HR 4 bit0. Exception 04 becomes "run refused: ...".
  void set_running(bool running) override;
  instruments::ChamberStatus status() override;  // IR 6-8
  void reset_alarms() override;                  // HR 4 with bit1 set, bit0 kept
  std::shared_ptr<Connection> connection() const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace hb::modbus
