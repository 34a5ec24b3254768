#pragma once
// The simulated VMS-12-style coil controller as a device: the behaviour of
// docs/protocols/coil-controller-modbus.md without the registers. The Modbus server maps registers
// onto it; the in-process SimCoilController calls it directly. All methods are thread-safe.
//
// The state is evaluated lazily: every call first integrates the loop from the last evaluated
// time to clock.now_s() (analytically, so the first-order lag is exact). Time never runs
// backwards: a request for an earlier time is answered with the latest state.
// The simulation has no ambient field: with the output off the coils carry no current and
// the field at the DUT decays (τ) to 0 nT, plus the residual noise, which is always present.
#include <cstdint>
#include <functional>
#include <mutex>
#include <random>
#include <stdexcept>
#include <string>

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
  // What the DUT sees at time t: the true field plus a fresh residual-noise draw per axis.
  Vec3 field_at_dut_nT(double t_s);

  // --- the world around the controller (tests and fault injection) ---
  void set_interlock_closed(bool closed);  // opening: ramp to zero, output off, fault bit 4
  void set_estop_released(bool released);
  void latch_fault(std::uint16_t fault_bits);       // also drops output
  void set_server_heartbeat_running(bool running);  // "stop the server heartbeat" fault
  void on_dut_power(std::function<void(bool on, double t_s)> hook);
  // Models a host driver's timer thread: while running, the heartbeat counts as fed at every
  // control cycle. The in-process SimCoilController uses it because a virtual clock jumps
  // over its sleeps, where a real driver's timer would keep feeding; stopping it is the
  // "host hung" fault.
  void set_host_feeder_running(bool running);

 private:
  // Integrates the control loop and the watchdog to t_s. Const because reading a register
  // may advance the lazily evaluated state (which is therefore mutable).
  void advance_locked(double t_s) const;
  Vec3 loop_target_locked() const;      // where the loop drives the field (limits applied)
  Vec3 commanded_field_locked() const;  // the setpoint, or current setpoint × coil constant
  bool output_on_locked() const;
  void drop_output_locked() const;
  void go_safe_locked() const;  // ramp to zero and drop output (watchdog, interlock, e-stop)
  double now_locked() const;

  struct State {
    // Host-writable (holding registers).
    Vec3 setpoint_nT{};
    std::uint16_t control = 0;  // bit1 (fault reset) is never stored
    std::uint16_t watchdog_ms = 0;
    std::uint16_t heartbeat = 0;
    double slew_nT_per_s = 0.0;
    double settle_tolerance_nT = 5.0;
    Vec3 current_setpoint_A{};
    Vec3 coil_constant_nT_per_A{};
    Vec3 current_limit_A{};
    // The loop, as of t_s.
    double t_s = 0.0;
    double start_s = 0.0;
    Vec3 field_nT{};
    Vec3 ramp_nT{};  // the slewing internal target the field lags behind
    std::uint16_t faults = 0;
    double heartbeat_changed_s = 0.0;
    bool host_feeder_running = false;
    bool server_heartbeat_running = true;
    std::uint16_t server_heartbeat_base = 0;
    double server_heartbeat_since_s = 0.0;
    // The world around the controller.
    bool dut_power = true;
    bool interlock_closed = true;
    bool estop_released = true;
    std::function<void(bool, double)> dut_power_hook;
  };

  CoilParams params_;
  instruments::Clock& clock_;
  mutable std::mutex mutex_;
  mutable std::mt19937_64 rng_;
  mutable State state_;
};

}  // namespace hb::sim
