#include "hb/sim/sim_instruments.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>

#include "hb/instruments/sensor_catalog.hpp"

namespace hb::sim {

namespace {

constexpr const char* kCoilName = "coil controller (sim)";
constexpr const char* kMagName = "magnetometer (sim)";

std::string format_s(double s) {
  char buf[32];
  std::snprintf(buf, sizeof buf, "%g", s);
  return buf;
}

// Beyond the link's capacity the real sensor returns wrong readings, so the simulator
// refuses the combination instead of imitating garbage.
int max_rate_sps(bool binary, int baud) {
  return instruments::kHmr2300.max_rate_sps(
      binary ? instruments::OutputFormat::binary : instruments::OutputFormat::ascii, baud);
}

}  // namespace

// --- SimCoilController ---

SimCoilController::SimCoilController(SimWorld& world) : world_(world) {}

void SimCoilController::feed() {
  world_.apply_due_faults();
  if (!watchdog_armed_) return;
  ++heartbeat_;
  world_.coil.write_heartbeat(heartbeat_);
}

instruments::Identity SimCoilController::identify() {
  feed();
  const auto& p = world_.coil.params();
  const unsigned v = CoilSystem::kProtocolVersion;
  return {p.model, p.serial, std::to_string(v >> 8) + "." + std::to_string(v & 0xFFu)};
}

double SimCoilController::field_limit_nT() {
  feed();
  return world_.coil.field_limit_nT();
}

void SimCoilController::set_field(const instruments::Vec3& setpoint_nT) {
  feed();
  const double limit = world_.coil.field_limit_nT();
  for (double x : setpoint_nT) {
    if (!std::isfinite(x) || std::abs(x) > limit) {
      throw instruments::InstrumentError(kCoilName, "set_field",
                                         "setpoint " + format_s(x) +
                                             " nT is beyond the field limit of " + format_s(limit) +
                                             " nT or not finite");
    }
  }
  try {
    world_.coil.set_setpoint_nT(setpoint_nT);
  } catch (const DeviceRefusal& e) {
    throw instruments::InstrumentError(kCoilName, "set_field", e.what());
  }
}

instruments::Vec3 SimCoilController::read_field() {
  feed();
  return world_.coil.readback_nT();
}

instruments::Vec3 SimCoilController::read_current_A() {
  feed();
  return world_.coil.current_A();
}

void SimCoilController::set_output(bool enabled) {
  feed();
  // Enabling selects closed-loop field mode, as the Modbus driver does: direct-current mode
  // would bypass the field limit of set_field().
  const std::uint16_t mode =
      enabled ? 0u
              : static_cast<std::uint16_t>(world_.coil.control() & CoilSystem::kControlModeCurrent);
  try {
    world_.coil.write_control(
        static_cast<std::uint16_t>(mode | (enabled ? CoilSystem::kControlOutputEnable : 0u)));
  } catch (const DeviceRefusal& e) {
    throw instruments::InstrumentError(kCoilName, "set_output", e.what());
  }
}

instruments::CoilStatus SimCoilController::status() {
  feed();
  const std::uint16_t s = world_.coil.status();
  instruments::CoilStatus out;
  out.output_on = s & CoilSystem::kStatusOutputOn;
  out.settled = s & CoilSystem::kStatusSettled;
  out.ramping = s & CoilSystem::kStatusRamping;
  out.remote = s & CoilSystem::kStatusRemote;
  out.interlock_ok = s & CoilSystem::kStatusInterlockOk;
  out.any_fault = s & CoilSystem::kStatusAnyFault;
  out.faults = world_.coil.faults();
  out.server_heartbeat = world_.coil.server_heartbeat();
  return out;
}

void SimCoilController::reset_faults() {
  feed();
  try {
    world_.coil.write_control(
        static_cast<std::uint16_t>(world_.coil.control() | CoilSystem::kControlFaultReset));
  } catch (const DeviceRefusal& e) {
    throw instruments::InstrumentError(kCoilName, "reset_faults", e.what());
  }
}

void SimCoilController::arm_watchdog(std::chrono::milliseconds timeout) {
  world_.apply_due_faults();
  const auto ms = std::clamp<std::chrono::milliseconds::rep>(timeout.count(), 1, 65535);
  world_.coil.set_watchdog_ms(static_cast<std::uint16_t>(ms));
  world_.coil.set_host_feeder_running(true);
  watchdog_armed_ = true;
  feed();
}

void SimCoilController::disarm_watchdog() {
  world_.apply_due_faults();
  watchdog_armed_ = false;
  world_.coil.set_watchdog_ms(0);
  world_.coil.set_host_feeder_running(false);
}

// --- SimMagnetometer ---

SimMagnetometer::SimMagnetometer(SimWorld& world) : world_(world) {}

void SimMagnetometer::require_powered(const char* operation) const {
  world_.apply_due_faults();
  if (!world_.sensor.powered()) {
    throw instruments::InstrumentError(kMagName, operation, "no reply: the sensor is unpowered");
  }
  if (world_.sensor.silent()) {
    throw instruments::InstrumentError(kMagName, operation, "no reply: the sensor is silent");
  }
}

instruments::Identity SimMagnetometer::identify() {
  require_powered("identify");
  const auto& t = world_.sensor.truth();
  return {t.model, t.serial, t.firmware};
}

void SimMagnetometer::configure(const instruments::MagnetometerSettings& settings) {
  streaming_ = false;
  const double rounded = std::round(settings.rate_hz);
  const int rate = static_cast<int>(rounded);
  if (!(std::abs(settings.rate_hz - rounded) < 1e-9) || !SensorModel::is_supported_rate(rate)) {
    throw instruments::InstrumentError(kMagName, "configure",
                                       "rate " + format_s(settings.rate_hz) +
                                           " Hz is not one the HMR2300 offers (" +
                                           instruments::kHmr2300.rates_text() + ")");
  }
  require_powered("configure");
  SensorSettings s = world_.sensor.settings();
  const bool binary = settings.format == instruments::OutputFormat::binary;
  if (rate > max_rate_sps(binary, s.baud)) {
    throw instruments::InstrumentError(
        kMagName, "configure",
        std::to_string(rate) + " sps in " + instruments::to_string(settings.format) + " at " +
            std::to_string(s.baud) + " baud is beyond the link's capacity of " +
            std::to_string(max_rate_sps(binary, s.baud)) + " sps");
  }
  s.rate_sps = rate;
  s.binary = binary;
  world_.sensor.apply(s);
}

void SimMagnetometer::start_stream() {
  world_.apply_due_faults();
  // A command sent to an unpowered or silent sensor is lost: the stream does not start.
  streaming_ = world_.sensor.powered() && !world_.sensor.silent();
  stream_power_up_ = world_.sensor.power_ups();
  stream_start_s_ = world_.clock.now_s();
  rate_sps_ = world_.sensor.settings().rate_sps;
  next_index_ = 0;
}

void SimMagnetometer::stop_stream() { streaming_ = false; }

std::vector<instruments::MagSample> SimMagnetometer::read(std::size_t n, double timeout_s) {
  auto& clock = world_.clock;
  std::vector<instruments::MagSample> out;
  out.reserve(n);
  // The deadline restarts at every reading, as on the real link.
  double last_s = clock.now_s();
  const auto silent = [&] {
    clock.sleep_until(last_s + timeout_s);
    return instruments::InstrumentError(kMagName, "read",
                                        "no reading within " + format_s(timeout_s) + " s");
  };
  const auto at = [&](std::uint64_t i) { return stream_start_s_ + i / rate_sps_; };
  while (out.size() < n) {
    world_.apply_due_faults();
    if (!streaming_ || world_.sensor.power_ups() != stream_power_up_) throw silent();
    // Readings nobody waited for are gone (no buffering between calls): skip to the first
    // one at or after now.
    const double now = clock.now_s();
    if (at(next_index_) < now) {
      next_index_ =
          static_cast<std::uint64_t>(std::ceil((now - stream_start_s_) * rate_sps_ - 1e-9));
    }
    const double t = at(next_index_);
    if (t - last_s > timeout_s) throw silent();
    clock.sleep_until(t);
    ++next_index_;
    // A fault due by now (an unplug, a silence) takes this reading already.
    world_.apply_due_faults();
    if (!world_.sensor.powered() || world_.sensor.silent()) continue;  // nothing sent at t
    const SensorReading r = world_.sensor.sample(t);
    ++counters_.frames;
    instruments::MagSample m;
    m.t_s = t;
    m.field_nT = r.field_nT;
    m.raw = r.counts;
    m.valid = r.valid;
    out.push_back(m);
    last_s = t;
  }
  return out;
}

void SimMagnetometer::power_cycled() { streaming_ = false; }

instruments::MagnetometerCounters SimMagnetometer::counters() const { return counters_; }

// --- SimPowerSwitch ---

SimPowerSwitch::SimPowerSwitch(SimWorld& world) : world_(world) {}

void SimPowerSwitch::set_power(bool on) {
  world_.apply_due_faults();
  world_.coil.set_dut_power(on);
}

bool SimPowerSwitch::power() {
  world_.apply_due_faults();
  return world_.coil.dut_power();
}

}  // namespace hb::sim
