#pragma once
// The simulated temperature chamber as a device (docs/simulation.md "The chamber"): setpoint,
// ramp, run/stop and alarms as the controller holds them, and the air and DUT temperatures
// they lead to, on the world's clock. The Modbus server of `bench sim` and the in-process
// SimChamber both drive it. Thread-safe.
#include <cstdint>
#include <mutex>
#include <random>

#include "hb/instruments/chamber.hpp"
#include "hb/instruments/clock.hpp"
#include "hb/sim/coil_system.hpp"
#include "hb/sim/physics.hpp"

namespace hb::sim {

class ChamberModel {
 public:
  // Starts stopped, everything at the room's temperature, setpoint there too.
  ChamberModel(const ChamberParams& params, instruments::Clock& clock, std::uint64_t seed);

  const ChamberParams& params() const { return params_; }
  // DeviceRefusal(illegal_value) for a setpoint outside min_C..max_C or not finite.
  void set_setpoint_C(double setpoint_C);
  double setpoint_C() const;
  // DeviceRefusal(illegal_value) below 0 or not finite.
  void set_ramp_rate_C_per_min(double rate_C_per_min);
  double ramp_rate_C_per_min() const;
  // DeviceRefusal(illegal_value) at or below 0.
  void set_deviation_band_C(double band_C);
  double deviation_band_C() const;
  // DeviceRefusal(device_failure) for run while an alarm is latched. Starting a run starts
  // the ramp from the air's temperature, as controllers do (no jump of the working setpoint).
  void set_running(bool running);
  void reset_alarms();  // clears every latched alarm
  // A latched alarm stops a running chamber (its cut-out opened).
  void latch_alarm(std::uint16_t bits);

  // What the probes read now (with their noise), and the status bits.
  instruments::ChamberReading reading();
  instruments::ChamberStatus status();
  // The DUT's true temperature at t_s (no probe noise): the sensor model's.
  double dut_C(double t_s);
  double air_C(double t_s);

 private:
  struct State {
    double t_s = 0.0;
    double working_C = 0.0;
    double air_C = 0.0;
    double dut_C = 0.0;
  };
  void advance_locked(double t_s);

  ChamberParams params_;
  instruments::Clock& clock_;
  mutable std::mutex mutex_;
  std::mt19937_64 rng_;
  std::normal_distribution<double> unit_normal_{0.0, 1.0};
  State state_;
  double setpoint_C_;
  double ramp_C_per_min_;
  double band_C_;
  bool running_ = false;
  std::uint16_t alarms_ = 0;
};

// The in-process chamber on a ChamberModel. `limits` narrows the model's range, as the Modbus
// driver's limits narrow the controller's.
class SimChamber final : public instruments::Chamber {
 public:
  SimChamber(ChamberModel& model, instruments::TemperatureRange limits);
  instruments::Identity identify() override;
  instruments::TemperatureRange setpoint_range_C() override;
  void set_setpoint_C(double setpoint_C) override;
  double setpoint_C() override;
  void set_ramp_rate_C_per_min(double rate_C_per_min) override;
  instruments::ChamberReading read_temperature() override;
  void set_running(bool running) override;
  instruments::ChamberStatus status() override;
  void reset_alarms() override;

 private:
  ChamberModel& model_;
  instruments::TemperatureRange limits_;
};

}  // namespace hb::sim
