#pragma once
// The register map of docs/protocols/chamber-modbus.md, in one place for the chamber driver and
// the simulator's server. PDU addresses (starting at 0). Values are packed as the coil
// controller's are (packing.hpp): float32 high word first, string16.
#include <cstdint>

namespace hb::modbus::chamber {

// Holding registers: FC03 read, FC06/FC16 write.
enum class Holding : std::uint16_t {
  setpoint_C = 0,           // float32, the temperature to reach
  ramp_rate_C_per_min = 2,  // float32, 0 = step to the setpoint at once
  control = 4,              // uint16: kControl* bits
  deviation_band_C = 5,     // float32, half-width of "at setpoint" and of the deviation alarm
  setpoint_low_C = 7,       // float32, read-only: the lowest setpoint the chamber takes
  setpoint_high_C = 9,      // float32, read-only: the highest
};
inline constexpr int kHoldingEnd = 11;

// Input registers: FC04.
enum class Input : std::uint16_t {
  air_C = 0,               // float32, process value (the control probe in the air stream)
  working_setpoint_C = 2,  // float32, where the ramp is now
  dut_C = 4,               // float32, auxiliary probe (fixed to the DUT)
  status = 6,              // uint16: kStatus* bits
  alarms = 7,              // uint16: instruments::ChamberAlarm bits
  server_heartbeat = 8,    // uint16, +1 every control cycle (100 ms)
  protocol_version = 9,    // uint16, major·256 + minor
  model = 10,              // string16, 8 registers
  serial = 18,             // string16, 8 registers
};
inline constexpr int kInputEnd = 26;

inline constexpr std::uint16_t kControlRun = 1u << 0;
inline constexpr std::uint16_t kControlAlarmReset = 1u << 1;  // self-clearing

inline constexpr std::uint16_t kStatusRunning = 1u << 0;
inline constexpr std::uint16_t kStatusRamping = 1u << 1;
inline constexpr std::uint16_t kStatusAtSetpoint = 1u << 2;
inline constexpr std::uint16_t kStatusAnyAlarm = 1u << 3;

inline constexpr std::uint16_t kProtocolMajor = 1;  // this map is protocol 1.0 (0x0100)

constexpr int addr(Holding r) { return static_cast<int>(r); }
constexpr int addr(Input r) { return static_cast<int>(r); }

}  // namespace hb::modbus::chamber
