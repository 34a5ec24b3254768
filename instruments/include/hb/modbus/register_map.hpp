#pragma once
// The register map of docs/protocols/coil-controller-modbus.md, in one place for the driver and the
// simulator's server. PDU addresses (starting at 0).
#include <cstdint>

namespace hb::modbus {

// Holding registers: FC03 read, FC06/FC16 write.
enum class Holding : std::uint16_t {
  setpoint_nT = 0,              // float32×3 x,y,z; written together in one FC16
  control = 6,                  // uint16: kControl* bits
  watchdog_ms = 7,              // uint16, 0 = off
  heartbeat = 8,                // uint16, the host changes it to feed the watchdog
  slew_nT_per_s = 9,            // float32, 0 = step
  settle_tolerance_nT = 11,     // float32
  field_limit_nT = 13,          // float32, read-only to the host
  current_setpoint_A = 16,      // float32×3, direct-current mode
  coil_constant_nT_per_A = 32,  // float32×3
  current_limit_A = 38,         // float32×3
};
inline constexpr int kHoldingEnd = 44;  // one past the last holding register

// Input registers: FC04.
enum class Input : std::uint16_t {
  field_nT = 0,           // float32×3, reference magnetometer
  current_A = 6,          // float32×3
  voltage_V = 12,         // float32×3
  status = 18,            // uint16: kStatus* bits
  faults = 19,            // uint16: instruments::CoilFault bits
  server_heartbeat = 20,  // uint16, increments every control cycle
  uptime_s = 21,          // uint32
  protocol_version = 23,  // uint16, major·256 + minor
  model = 24,             // string16, 8 registers
  serial = 32,            // string16, 8 registers
};
inline constexpr int kInputEnd = 40;
inline constexpr int kStringRegisters = 8;

enum class Coil : std::uint16_t { dut_power = 0 };  // FC01/FC05 (FC15)
inline constexpr int kCoilEnd = 1;

enum class DiscreteInput : std::uint16_t { interlock_closed = 0, estop_released = 1 };  // FC02
inline constexpr int kDiscreteInputEnd = 2;

inline constexpr std::uint16_t kControlOutputEnable = 1u << 0;
inline constexpr std::uint16_t kControlFaultReset = 1u << 1;  // self-clearing
inline constexpr std::uint16_t kControlModeCurrent = 1u << 2;

inline constexpr std::uint16_t kStatusOutputOn = 1u << 0;
inline constexpr std::uint16_t kStatusSettled = 1u << 1;
inline constexpr std::uint16_t kStatusRamping = 1u << 2;
inline constexpr std::uint16_t kStatusRemote = 1u << 3;
inline constexpr std::uint16_t kStatusInterlockOk = 1u << 4;
inline constexpr std::uint16_t kStatusAnyFault = 1u << 5;

// Exception codes of the spec's "Exceptions" (plus 01 for a function outside the map).
inline constexpr int kExceptionIllegalFunction = 1;
inline constexpr int kExceptionIllegalAddress = 2;
inline constexpr int kExceptionIllegalValue = 3;
inline constexpr int kExceptionDeviceFailure = 4;

inline constexpr std::uint16_t kProtocolMajor = 1;  // this map is protocol 1.0 (0x0100)

constexpr int addr(Holding r) { return static_cast<int>(r); }
constexpr int addr(Input r) { return static_cast<int>(r); }
constexpr int addr(Coil r) { return static_cast<int>(r); }
constexpr int addr(DiscreteInput r) { return static_cast<int>(r); }

}  // namespace hb::modbus
