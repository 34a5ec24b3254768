#pragma once
// The temperature chamber as a thermal calibration needs it (docs/protocols/chamber-modbus.md
// gives the controller behind it). Implemented by the Modbus driver and by the simulator.
#include <cstdint>
#include <string>

#include "hb/instruments/types.hpp"

namespace hb::instruments {

// A closed interval of temperatures, in °C.
struct TemperatureRange {
  double min_C = 0.0;
  double max_C = 0.0;
  bool contains(double t_C) const { return t_C >= min_C && t_C <= max_C; }
};

// What the chamber measures: the air (the controller's process value), the setpoint the
// controller works to while it ramps, and its auxiliary probe, which sits on the DUT.
struct ChamberReading {
  double air_C = 0.0;
  double working_setpoint_C = 0.0;
  double dut_C = 0.0;
};

struct ChamberStatus {
  bool running = false;
  bool ramping = false;      // the working setpoint has not reached the setpoint yet
  bool at_setpoint = false;  // the air within the deviation band of the setpoint
  bool any_alarm = false;
  std::uint16_t alarms = 0;  // bit meanings: ChamberAlarm below
  std::uint16_t server_heartbeat = 0;
};

// Alarm bits of the controller's alarm register.
enum class ChamberAlarm : std::uint16_t {
  high_limit = 1u << 0,     // the independent over-temperature cut-out tripped
  low_limit = 1u << 1,      // under-temperature cut-out
  probe_break = 1u << 2,    // the air probe is open or shorted
  door_open = 1u << 3,      // the door switch opened while running
  deviation = 1u << 4,      // the air left the band around a reached setpoint
  refrigeration = 1u << 5,  // compressor or coolant fault
};
// "high limit, door open" etc.; "none" for 0.
std::string describe_chamber_alarms(std::uint16_t alarms);

class Chamber {
 public:
  Chamber() = default;
  Chamber(const Chamber&) = delete;  // unique ownership of hardware
  Chamber& operator=(const Chamber&) = delete;
  virtual ~Chamber() = default;

  virtual Identity identify() = 0;
  // The setpoints this chamber accepts: the controller's own range narrowed by the limits it
  // was given (the sensor's operating range).
  virtual TemperatureRange setpoint_range_C() = 0;
  // Throws InstrumentError for a setpoint outside setpoint_range_C() (nothing written).
  virtual void set_setpoint_C(double setpoint_C) = 0;
  virtual double setpoint_C() = 0;
  // How fast the working setpoint moves towards a new setpoint; 0 steps at once.
  virtual void set_ramp_rate_C_per_min(double rate_C_per_min) = 0;
  virtual ChamberReading read_temperature() = 0;
  // Run (the controller regulates) or stop (heating and cooling off, the air drifts).
  // Throws InstrumentError when the controller refuses to run with an alarm latched.
  virtual void set_running(bool running) = 0;
  virtual ChamberStatus status() = 0;
  virtual void reset_alarms() = 0;
};

}  // namespace hb::instruments
