#include "hb/sim/coil_system.hpp"

#include <algorithm>
#include <cmath>

#include "hb/instruments/coil_controller.hpp"

namespace hb::sim {

namespace {

constexpr double kControlCycleS =
    0.010;  // server_heartbeat period (docs/protocols/coil-controller-modbus.md)
constexpr auto kWatchdogBit = static_cast<std::uint16_t>(instruments::CoilFault::watchdog);
constexpr auto kInterlockBit = static_cast<std::uint16_t>(instruments::CoilFault::interlock_open);

// Whole control cycles in `elapsed_s`; the epsilon keeps exact multiples of 10 ms
// (0.03 / 0.01 = 2.999…) on their cycle.
std::uint64_t control_cycles(double elapsed_s) {
  return static_cast<std::uint64_t>(std::max(0.0, std::floor(elapsed_s / kControlCycleS + 1e-6)));
}

std::string axis_name(std::size_t i) { return std::string(1, static_cast<char>('x' + i)); }

}  // namespace

CoilSystem::CoilSystem(const CoilParams& params, instruments::Clock& clock, std::uint64_t seed)
    : params_(params), clock_(clock), rng_(seed) {
  auto& s = state_;
  s.settle_tolerance_nT = params.settle_tolerance_nT;
  s.coil_constant_nT_per_A.fill(params.coil_constant_nT_per_A);
  s.current_limit_A.fill(params.current_limit_A);
  s.t_s = clock.now_s();
  s.start_s = s.t_s;
  s.heartbeat_changed_s = s.t_s;
  s.server_heartbeat_since_s = s.t_s;
}

double CoilSystem::now_locked() const { return clock_.now_s(); }

bool CoilSystem::output_on_locked() const { return (state_.control & kControlOutputEnable) != 0; }

Vec3 CoilSystem::commanded_field_locked() const {
  const auto& s = state_;
  if (!(s.control & kControlModeCurrent)) return s.setpoint_nT;
  Vec3 out{};
  for (std::size_t i = 0; i < 3; ++i)
    out[i] = s.current_setpoint_A[i] * s.coil_constant_nT_per_A[i];
  return out;
}

Vec3 CoilSystem::loop_target_locked() const {
  // The supply current-limits: a closed-loop setpoint that needs more than the limit saturates
  // at limit × coil constant (and never reports settled).
  const auto& s = state_;
  Vec3 target = commanded_field_locked();
  for (std::size_t i = 0; i < 3; ++i) {
    const double max_nT = s.current_limit_A[i] * s.coil_constant_nT_per_A[i];
    target[i] = std::clamp(target[i], -max_nT, max_nT);
  }
  return target;
}

void CoilSystem::drop_output_locked() const {
  state_.control = static_cast<std::uint16_t>(state_.control & ~kControlOutputEnable);
}

void CoilSystem::go_safe_locked() const {
  state_.setpoint_nT = {};
  state_.current_setpoint_A = {};
  drop_output_locked();
}

void CoilSystem::advance_locked(double t_s) const {
  auto& s = state_;
  // Piecewise-analytic integration of dB/dt = (c(t) − B)/τ with a command c that is constant
  // or ramps linearly; segments end at a ramp's end or a watchdog trip. For c = c0 + v·t the
  // error e = B − c obeys de/dt = −e/τ − v, so e(t) = −vτ + (e0 + vτ)·e^{−t/τ}.
  while (s.t_s < t_s) {
    double end = t_s;
    bool trip = false;
    if (s.watchdog_ms > 0 && !s.host_feeder_running && !(s.faults & kWatchdogBit)) {
      const double trip_s = s.heartbeat_changed_s + s.watchdog_ms / 1000.0;
      if (trip_s <= end) {
        end = std::max(trip_s, s.t_s);
        trip = true;
      }
    }
    const bool on = output_on_locked();
    const Vec3 target = on ? loop_target_locked() : Vec3{};
    Vec3 v{};
    int ending_axis = -1;
    if (on && s.slew_nT_per_s > 0.0) {
      for (std::size_t i = 0; i < 3; ++i) {
        const double diff = target[i] - s.ramp_nT[i];
        if (diff == 0.0) continue;
        v[i] = std::copysign(s.slew_nT_per_s, diff);
        const double axis_end = s.t_s + std::abs(diff) / s.slew_nT_per_s;
        if (axis_end < end) {
          end = axis_end;
          ending_axis = static_cast<int>(i);
          trip = false;
        }
      }
    } else if (on) {
      s.ramp_nT = target;
    }
    const double dt = end - s.t_s;
    const double decay = std::exp(-dt / params_.tau_s);
    for (std::size_t i = 0; i < 3; ++i) {
      const double c0 = on ? s.ramp_nT[i] : 0.0;
      const double vt = v[i] * params_.tau_s;
      const double e = -vt + (s.field_nT[i] - c0 + vt) * decay;
      const double c1 = c0 + v[i] * dt;
      s.field_nT[i] = c1 + e;
      if (v[i] != 0.0) {
        const bool done = static_cast<int>(i) == ending_axis || (target[i] - c1) * v[i] <= 0.0;
        s.ramp_nT[i] = done ? target[i] : c1;
      }
    }
    s.t_s = end;
    if (trip) {
      s.faults |= kWatchdogBit;
      go_safe_locked();
    }
  }
}

void CoilSystem::set_setpoint_nT(const Vec3& setpoint_nT) {
  std::lock_guard lock(mutex_);
  for (std::size_t i = 0; i < 3; ++i) {
    if (!std::isfinite(setpoint_nT[i]) || std::abs(setpoint_nT[i]) > params_.field_limit_nT) {
      throw DeviceRefusal(DeviceRefusal::Kind::illegal_value,
                          "setpoint " + axis_name(i) + " = " + std::to_string(setpoint_nT[i]) +
                              " nT is beyond the field limit of " +
                              std::to_string(params_.field_limit_nT) + " nT or not finite");
    }
  }
  advance_locked(now_locked());
  state_.setpoint_nT = setpoint_nT;
}

Vec3 CoilSystem::setpoint_nT() const {
  std::lock_guard lock(mutex_);
  advance_locked(now_locked());
  return state_.setpoint_nT;
}

void CoilSystem::write_control(std::uint16_t control) {
  std::lock_guard lock(mutex_);
  const double now = now_locked();
  advance_locked(now);
  auto& s = state_;
  std::uint16_t faults = s.faults;
  if (control & kControlFaultReset) {
    // Clear what no longer has a cause: the safety chain must be closed for bit 4; a watchdog
    // fault restarts the timer; injected faults are one-off events.
    faults = (s.interlock_closed && s.estop_released) ? 0 : (faults & kInterlockBit);
  }
  if ((control & kControlOutputEnable) && !output_on_locked() &&
      (faults != 0 || !s.interlock_closed || !s.estop_released)) {
    throw DeviceRefusal(DeviceRefusal::Kind::device_failure,
                        "output enable refused: " +
                            (faults != 0 ? "faults latched: " + instruments::describe_faults(faults)
                                         : std::string("interlock open")));
  }
  if (s.faults != faults) {
    s.faults = faults;
    s.heartbeat_changed_s = now;
  }
  const bool was_on = output_on_locked();
  s.control = static_cast<std::uint16_t>(control & (kControlOutputEnable | kControlModeCurrent));
  // Bumpless start: a slewing loop ramps from where the field is, not from a stale target.
  if (!was_on && output_on_locked()) s.ramp_nT = s.field_nT;
}

std::uint16_t CoilSystem::control() const {
  std::lock_guard lock(mutex_);
  advance_locked(now_locked());
  return state_.control;
}

void CoilSystem::set_watchdog_ms(std::uint16_t ms) {
  std::lock_guard lock(mutex_);
  const double now = now_locked();
  advance_locked(now);
  state_.watchdog_ms = ms;
  state_.heartbeat_changed_s = now;  // arming starts a fresh timeout
}

std::uint16_t CoilSystem::watchdog_ms() const {
  std::lock_guard lock(mutex_);
  return state_.watchdog_ms;
}

void CoilSystem::write_heartbeat(std::uint16_t value) {
  std::lock_guard lock(mutex_);
  const double now = now_locked();
  advance_locked(now);
  if (value != state_.heartbeat) state_.heartbeat_changed_s = now;
  state_.heartbeat = value;
}

std::uint16_t CoilSystem::heartbeat() const {
  std::lock_guard lock(mutex_);
  return state_.heartbeat;
}

void CoilSystem::set_slew_nT_per_s(double slew) {
  std::lock_guard lock(mutex_);
  if (!std::isfinite(slew) || slew < 0.0) {
    throw DeviceRefusal(DeviceRefusal::Kind::illegal_value,
                        "slew " + std::to_string(slew) + " nT/s must be finite and >= 0");
  }
  advance_locked(now_locked());
  state_.slew_nT_per_s = slew;
}

double CoilSystem::slew_nT_per_s() const {
  std::lock_guard lock(mutex_);
  return state_.slew_nT_per_s;
}

void CoilSystem::set_settle_tolerance_nT(double tol) {
  std::lock_guard lock(mutex_);
  if (!std::isfinite(tol) || tol <= 0.0) {
    throw DeviceRefusal(DeviceRefusal::Kind::illegal_value,
                        "settle tolerance " + std::to_string(tol) + " nT must be finite and > 0");
  }
  state_.settle_tolerance_nT = tol;
}

double CoilSystem::settle_tolerance_nT() const {
  std::lock_guard lock(mutex_);
  return state_.settle_tolerance_nT;
}

double CoilSystem::field_limit_nT() const { return params_.field_limit_nT; }

void CoilSystem::set_current_setpoint_A(const Vec3& current_A) {
  std::lock_guard lock(mutex_);
  for (std::size_t i = 0; i < 3; ++i) {
    if (!std::isfinite(current_A[i]) || std::abs(current_A[i]) > state_.current_limit_A[i]) {
      throw DeviceRefusal(DeviceRefusal::Kind::illegal_value,
                          "current setpoint " + axis_name(i) + " = " +
                              std::to_string(current_A[i]) + " A is beyond the limit of " +
                              std::to_string(state_.current_limit_A[i]) + " A or not finite");
    }
  }
  advance_locked(now_locked());
  state_.current_setpoint_A = current_A;
}

Vec3 CoilSystem::current_setpoint_A() const {
  std::lock_guard lock(mutex_);
  advance_locked(now_locked());
  return state_.current_setpoint_A;
}

void CoilSystem::set_coil_constant_nT_per_A(const Vec3& k) {
  std::lock_guard lock(mutex_);
  for (double x : k) {
    if (!std::isfinite(x) || x <= 0.0) {
      throw DeviceRefusal(DeviceRefusal::Kind::illegal_value,
                          "coil constant must be finite and > 0");
    }
  }
  advance_locked(now_locked());
  state_.coil_constant_nT_per_A = k;
}

Vec3 CoilSystem::coil_constant_nT_per_A() const {
  std::lock_guard lock(mutex_);
  return state_.coil_constant_nT_per_A;
}

void CoilSystem::set_current_limit_A(const Vec3& limit_A) {
  std::lock_guard lock(mutex_);
  for (double x : limit_A) {
    if (!std::isfinite(x) || x <= 0.0) {
      throw DeviceRefusal(DeviceRefusal::Kind::illegal_value,
                          "current limit must be finite and > 0");
    }
  }
  advance_locked(now_locked());
  state_.current_limit_A = limit_A;
}

Vec3 CoilSystem::current_limit_A() const {
  std::lock_guard lock(mutex_);
  return state_.current_limit_A;
}

Vec3 CoilSystem::readback_nT() {
  std::lock_guard lock(mutex_);
  advance_locked(now_locked());
  Vec3 out = state_.field_nT;
  std::normal_distribution<double> unit(0.0, 1.0);
  for (double& x : out) x += params_.noise_nT * unit(rng_);
  return out;
}

Vec3 CoilSystem::current_A() {
  // Closed loop: the current is what the coil needs for the field it makes.
  std::lock_guard lock(mutex_);
  advance_locked(now_locked());
  Vec3 out{};
  for (std::size_t i = 0; i < 3; ++i) {
    out[i] = state_.field_nT[i] / state_.coil_constant_nT_per_A[i];
  }
  return out;
}

Vec3 CoilSystem::voltage_V() {
  Vec3 out = current_A();
  for (double& x : out) x *= params_.coil_resistance_ohm;
  return out;
}

std::uint16_t CoilSystem::status() {
  std::lock_guard lock(mutex_);
  advance_locked(now_locked());
  const auto& s = state_;
  std::uint16_t out = kStatusRemote;
  const bool on = output_on_locked();
  if (on) {
    out |= kStatusOutputOn;
    const Vec3 commanded = commanded_field_locked();
    const Vec3 target = loop_target_locked();
    bool settled = true;
    bool ramping = false;
    for (std::size_t i = 0; i < 3; ++i) {
      settled = settled && std::abs(s.field_nT[i] - commanded[i]) <= s.settle_tolerance_nT;
      ramping = ramping || (s.slew_nT_per_s > 0.0 && s.ramp_nT[i] != target[i]);
    }
    if (settled) out |= kStatusSettled;
    if (ramping) out |= kStatusRamping;
  }
  if (s.interlock_closed && s.estop_released) out |= kStatusInterlockOk;
  if (s.faults != 0) out |= kStatusAnyFault;
  return out;
}

std::uint16_t CoilSystem::faults() {
  std::lock_guard lock(mutex_);
  advance_locked(now_locked());
  return state_.faults;
}

std::uint16_t CoilSystem::server_heartbeat() {
  std::lock_guard lock(mutex_);
  const auto& s = state_;
  if (!s.server_heartbeat_running) return s.server_heartbeat_base;
  return static_cast<std::uint16_t>(s.server_heartbeat_base +
                                    control_cycles(now_locked() - s.server_heartbeat_since_s));
}

std::uint32_t CoilSystem::uptime_s() {
  std::lock_guard lock(mutex_);
  return static_cast<std::uint32_t>(std::max(0.0, std::floor(now_locked() - state_.start_s)));
}

void CoilSystem::set_dut_power(bool on) {
  std::function<void(bool, double)> hook;
  double now = 0.0;
  {
    std::lock_guard lock(mutex_);
    now = now_locked();
    advance_locked(now);
    if (state_.dut_power == on) return;
    state_.dut_power = on;
    hook = state_.dut_power_hook;
  }
  // Outside the lock: the hook takes the sensor's lock, and the sensor takes this one when
  // it samples the field, so holding both here could deadlock.
  if (hook) hook(on, now);
}

bool CoilSystem::dut_power() const {
  std::lock_guard lock(mutex_);
  return state_.dut_power;
}

bool CoilSystem::interlock_closed() const {
  std::lock_guard lock(mutex_);
  return state_.interlock_closed;
}

bool CoilSystem::estop_released() const {
  std::lock_guard lock(mutex_);
  return state_.estop_released;
}

Vec3 CoilSystem::field_nT(double t_s) {
  std::lock_guard lock(mutex_);
  advance_locked(t_s);
  return state_.field_nT;
}

Vec3 CoilSystem::field_at_dut_nT(double t_s) {
  std::lock_guard lock(mutex_);
  advance_locked(t_s);
  Vec3 out = state_.field_nT;
  std::normal_distribution<double> unit(0.0, 1.0);
  for (double& x : out) x += params_.noise_nT * unit(rng_);
  return out;
}

void CoilSystem::set_interlock_closed(bool closed) {
  std::lock_guard lock(mutex_);
  advance_locked(now_locked());
  state_.interlock_closed = closed;
  if (!closed) {
    state_.faults |= kInterlockBit;
    go_safe_locked();
  }
}

void CoilSystem::set_estop_released(bool released) {
  // The map has no e-stop fault bit: door and e-stop form one safety chain, so a pressed
  // e-stop latches "interlock open" (bit 4) and clears status "interlock ok".
  std::lock_guard lock(mutex_);
  advance_locked(now_locked());
  state_.estop_released = released;
  if (!released) {
    state_.faults |= kInterlockBit;
    go_safe_locked();
  }
}

void CoilSystem::latch_fault(std::uint16_t fault_bits) {
  std::lock_guard lock(mutex_);
  advance_locked(now_locked());
  if (fault_bits == 0) return;
  state_.faults |= fault_bits;
  drop_output_locked();
}

void CoilSystem::set_server_heartbeat_running(bool running) {
  std::lock_guard lock(mutex_);
  auto& s = state_;
  if (running == s.server_heartbeat_running) return;
  if (!running) {
    s.server_heartbeat_base = static_cast<std::uint16_t>(
        s.server_heartbeat_base + control_cycles(now_locked() - s.server_heartbeat_since_s));
  }
  s.server_heartbeat_since_s = now_locked();
  s.server_heartbeat_running = running;
}

void CoilSystem::on_dut_power(std::function<void(bool on, double t_s)> hook) {
  std::lock_guard lock(mutex_);
  state_.dut_power_hook = std::move(hook);
}

void CoilSystem::set_host_feeder_running(bool running) {
  std::lock_guard lock(mutex_);
  const double now = now_locked();
  advance_locked(now);
  state_.host_feeder_running = running;
  if (!running) state_.heartbeat_changed_s = now;  // the last feed was just now
}

}  // namespace hb::sim
