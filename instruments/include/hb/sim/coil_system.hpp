#pragma once
// The simulated VMS-12-style coil controller as a device: the behaviour of
// spec/coil-controller-modbus.md without the registers. The Modbus server maps registers onto
// it; the in-process SimCoilController calls it directly. All methods are thread-safe.
#include <cstdint>
#include <functional>
#include <mutex>
#include <random>

#include "hb/sim/physics.hpp"

namespace hb::sim {

// Why a request was refused, in the controller's own terms (the server maps these to
// Modbus exceptions 03 and 04).
class DeviceRefusal : public std::runtime_error {
 public:
  enum class Kind { illegal_value, device_failure };
  DeviceRefusal(Kind kind, const std::string& what) : std::runtime_error(what), kind_(kind) {}
  Kind kind() const { return kind_; }

 private:
  Kind kind_;
};

class CoilSystem {
 public:
  // Status bits (input register 18) and control bits (holding register 6).
  static constexpr std::uint16_t kStatusOutputOn = 1u << 0, kStatusSettled = 1u << 1,
                                 kStatusRamping = 1u << 2, kStatusRemote = 1u << 3,
                                 kStatusInterlockOk = 1u << 4, kStatusAnyFault = 1u << 5;
  static constexpr std::uint16_t kControlOutputEnable = 1u << 0, kControlFaultReset = 1u << 1,
                                 kControlModeCurrent = 1u << 2;

  CoilSystem(const CoilParams& params, instruments::Clock& clock, std::uint64_t seed);

  // --- host-writable state (holding registers) ---
  // Throws DeviceRefusal(illegal_value) for |x| > field_limit, NaN or infinity; then nothing
  // changes (and fault bit 6 is NOT latched: the write was refused, not applied).
  void set_setpoint_nT(const Vec3& setpoint_nT);
  Vec3 setpoint_nT() const;
  // Writes the control word. Output enable while a fault is latched or the interlock is open
  // throws DeviceRefusal(device_failure). Bit1 (fault reset) clears latched faults whose
  // cause is gone, and reads back as 0.
  void write_control(std::uint16_t control);
  std::uint16_t control() const;
  void set_watchdog_ms(std::uint16_t ms);
  std::uint16_t watchdog_ms() const;
  void write_heartbeat(std::uint16_t value);  // a change feeds the watchdog
  std::uint16_t heartbeat() const;
  void set_slew_nT_per_s(double slew);  // 0 = step (first-order lag only); < 0 refused
  double slew_nT_per_s() const;
  void set_settle_tolerance_nT(double tol);  // > 0
  double settle_tolerance_nT() const;
  double field_limit_nT() const;
  void set_current_setpoint_A(const Vec3& current_A);  // |i| > limit refused (illegal_value)
  Vec3 current_setpoint_A() const;
  void set_coil_constant_nT_per_A(const Vec3& k);
  Vec3 coil_constant_nT_per_A() const;
  void set_current_limit_A(const Vec3& limit_A);
  Vec3 current_limit_A() const;

  // --- readbacks (input registers), evaluated at clock.now_s() ---
  Vec3 readback_nT();  // true field + residual noise
  Vec3 current_A();
  Vec3 voltage_V();
  std::uint16_t status();
  std::uint16_t faults();
  std::uint16_t server_heartbeat();  // increments every control cycle (10 ms of sim time)
  std::uint32_t uptime_s();
  static constexpr std::uint16_t kProtocolVersion = 0x0100;
  const CoilParams& params() const { return params_; }

  // --- coils / discrete inputs ---
  void set_dut_power(bool on);  // calls the DUT power hook on a change
  bool dut_power() const;
  bool interlock_closed() const;
  bool estop_released() const;

  // --- physics: the true field at the DUT at time t (no residual noise) ---
  Vec3 field_nT(double t_s);

  // --- the world around the controller (tests and fault injection) ---
  void set_interlock_closed(bool closed);  // opening: ramp to zero, output off, fault bit 4
  void set_estop_released(bool released);
  void latch_fault(std::uint16_t fault_bits);  // also drops output
  void set_server_heartbeat_running(bool running);  // "stop the server heartbeat" fault
  void on_dut_power(std::function<void(bool on, double t_s)> hook);

 private:
  void advance_locked(double t_s);  // integrate the control loop and the watchdog to t_s

  CoilParams params_;
  instruments::Clock& clock_;
  mutable std::mutex mutex_;
  std::mt19937_64 rng_;
  // ... implementation state
  struct State;
  std::unique_ptr<State> state_;
};

}  // namespace hb::sim
