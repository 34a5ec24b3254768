#pragma once
// In-process simulated instruments: thin views of one SimWorld implementing the instrument
// interfaces, for the default bench on a virtual clock (and for tests). Every call first
// applies the world's device faults that are due (SimWorld::apply_due_faults), so a schedule's
// at_s faults reach the in-process bench on the virtual clock.
#include <memory>
#include <string>

#include "hb/instruments/coil_controller.hpp"
#include "hb/instruments/magnetometer.hpp"
#include "hb/instruments/power_switch.hpp"
#include "hb/sim/sensor_model.hpp"

namespace hb::sim {

class SimCoilController final : public instruments::CoilController {
 public:
  explicit SimCoilController(SimWorld& world);
  instruments::Identity identify() override;
  double field_limit_nT() override;
  void set_field(const instruments::Vec3& setpoint_nT) override;
  instruments::Vec3 read_field() override;
  instruments::Vec3 read_current_A() override;
  void set_output(bool enabled) override;
  instruments::CoilStatus status() override;
  void reset_faults() override;
  // The virtual clock has no timer thread: the heartbeat is fed on every call instead.
  void arm_watchdog(std::chrono::milliseconds timeout) override;
  void disarm_watchdog() override;

 private:
  SimWorld& world_;
  bool watchdog_armed_ = false;
  std::uint16_t heartbeat_ = 0;
  void feed();
};

// Samples at the sensor's rate on the world's clock: read(n) sleeps until each reading's
// time. A powered-off sensor is silent, and so is one that restarted (power-up leaves it
// polled), and so is a sensor_silent one (readings at its silent times are never sent):
// read() throws once `timeout_s` passes without a reading. Readings are not buffered between
// read() calls: read() returns the readings produced from the call on, on the stream's
// time grid (start + k / rate).
class SimMagnetometer final : public instruments::Magnetometer {
 public:
  explicit SimMagnetometer(SimWorld& world);
  instruments::Identity identify() override;
  void configure(const instruments::MagnetometerSettings& settings) override;
  void start_stream() override;
  void stop_stream() override;
  std::vector<instruments::MagSample> read(std::size_t n, double timeout_s) override;
  void power_cycled() override;
  instruments::MagnetometerCounters counters() const override;

 private:
  void require_powered(const char* operation) const;

  SimWorld& world_;
  bool streaming_ = false;
  std::uint64_t stream_power_up_ = 0;  // SensorModel::power_ups() when the stream started
  double stream_start_s_ = 0.0;
  double rate_sps_ = 20.0;
  std::uint64_t next_index_ = 0;  // reading k of the stream is at start + k / rate
  instruments::MagnetometerCounters counters_;
};

// The DUT supply through the simulated controller's relay.
class SimPowerSwitch final : public instruments::PowerSwitch {
 public:
  explicit SimPowerSwitch(SimWorld& world);
  void set_power(bool on) override;
  bool power() override;

 private:
  SimWorld& world_;
};

}  // namespace hb::sim
