#pragma once
// The coil controller as the sequencer needs it (docs/protocols/coil-controller-modbus.md gives the
// device behind it). Implemented by the Modbus driver and by the simulator.
#include <chrono>
#include <cstdint>

#include "hb/instruments/types.hpp"

namespace hb::instruments {

struct CoilStatus {
  bool output_on = false;
  bool settled = false;
  bool ramping = false;
  bool remote = false;
  bool interlock_ok = false;
  bool any_fault = false;
  std::uint16_t faults = 0;  // bit meanings: CoilFault below
  // IR 20: +1 every control cycle (10 ms), wrapping; frozen when the controller stopped.
  std::uint16_t server_heartbeat = 0;
};

// Fault bits of input register 19.
enum class CoilFault : std::uint16_t {
  overcurrent_x = 1u << 0,
  overcurrent_y = 1u << 1,
  overcurrent_z = 1u << 2,
  over_temperature = 1u << 3,
  interlock_open = 1u << 4,
  watchdog = 1u << 5,
  setpoint_out_of_range = 1u << 6,
  supply_comms = 1u << 7,
  open_coil = 1u << 8,
};
// "watchdog, interlock open" etc.; "none" for 0.
std::string describe_faults(std::uint16_t faults);

class CoilController {
 public:
  CoilController() = default;
  CoilController(const CoilController&) = delete;  // unique ownership of hardware
  CoilController& operator=(const CoilController&) = delete;
  virtual ~CoilController() = default;

  virtual Identity identify() = 0;
  // Largest |setpoint| allowed per axis, as the controller reports it.
  virtual double field_limit_nT() = 0;
  // Applies all three axes together. Throws InstrumentError for a setpoint beyond the limit
  // (checked before anything is written).
  virtual void set_field(const Vec3& setpoint_nT) = 0;
  virtual Vec3 read_field() = 0;  // the controller's reference magnetometer
  virtual Vec3 read_current_A() = 0;
  virtual void set_output(bool enabled) = 0;
  virtual CoilStatus status() = 0;
  virtual void reset_faults() = 0;
  // Arms the host watchdog and keeps it fed until disarm_watchdog() (or destruction).
  virtual void arm_watchdog(std::chrono::milliseconds timeout) = 0;
  virtual void disarm_watchdog() = 0;
};

}  // namespace hb::instruments
