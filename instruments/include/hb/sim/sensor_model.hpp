#pragma once
// The simulated HMR2300 as a device: power, EEPROM/volatile settings and the readings it
// would send, without the serial framing. The pty server (`bench sim`) and the in-process
// SimMagnetometer both drive it. Thread-safe.
#include <array>
#include <cstdint>
#include <functional>
#include <memory>
#include <mutex>
#include <optional>
#include <random>
#include <string>

#include "hb/instruments/sensor_catalog.hpp"
#include "hb/sim/chamber_model.hpp"
#include "hb/sim/coil_system.hpp"
#include "hb/sim/faults.hpp"
#include "hb/sim/physics.hpp"

namespace hb::sim {

struct SensorSettings {  // factory: ASCII, polled, 20 sps, S/R on, id 00
  int device_id = 0;
  bool binary = false;
  int rate_sps = instruments::kHmr2300.factory_rate_sps;
  bool set_reset_auto = true;
  bool zero_on = false;
  bool average_on = false;
  int baud = instruments::kHmr2300.factory_baud;
};

struct SensorReading {
  double t_s = 0.0;
  std::array<std::int32_t, 3> counts{};  // what the sensor sends (15 000 counts per gauss)
  Vec3 field_nT{};                       // counts × 100000/15000 (or unquantised if off)
  bool valid = true;                     // false for the 3 readings after power-up/set-reset
};

class SensorModel {
 public:
  static constexpr double kNanoteslaPerCount = instruments::kHmr2300.nT_per_count;
  static constexpr int kInvalidAfterPulse = 3;
  static constexpr std::int32_t kMaxCounts = instruments::kHmr2300.max_counts;
  static bool is_supported_rate(int rate_sps) {
    return instruments::kHmr2300.offers_rate(rate_sps);
  }

  // `field_at(t)` is the true field at the sensor (the coils').
  // The sensor starts powered, with a first δ_session draw.
  SensorModel(const SensorTruth& truth, std::function<Vec3(double t_s)> field_at,
              std::uint64_t seed);

  // Power-up: factory settings (or the stored EEPROM ones), a new δ_session draw, next 3
  // readings invalid. Power-down: silent.
  // The HMR2300 has no command that stores settings, so its EEPROM holds the factory ones.
  void set_power(bool on, double t_s);
  bool powered() const;
  // Counts power-ups, including the one at construction: an adapter that notes it when it
  // starts a stream can tell that the sensor restarted in polled mode since.
  std::uint64_t power_ups() const;
  SensorSettings settings() const;
  // Throws std::invalid_argument for a rate the sensor does not offer, an id outside 0–98 or
  // a baud the sensor catalog does not list. zero_on and average_on are stored but do not change
  // the readings (calibration leaves both off).
  void apply(const SensorSettings& s);
  void set_reset_pulse();  // manual ]S/]R: next 3 readings invalid
  // The reading the sensor produces at time t (advances the invalid-after-pulse counter).
  // A powered-off sensor produces nothing: throws std::logic_error (check powered() first).
  SensorReading sample(double t_s);
  const SensorTruth& truth() const { return truth_; }
  // The sensor's own temperature at t (set before any reading); without it the sensor sits
  // at its tempco's T_ref, where the temperature terms vanish.
  void set_temperature_source(std::function<double(double t_s)> temperature_C_at);
  Vec3 session_offset_nT() const;  // the current δ_session (for tests)

  // --- faults (faults.hpp); both outlast a power cycle, as a hardware fault would ---
  // Silent: the sensor sends nothing and ignores commands, but keeps its state. The model
  // only holds the flag; the link (pty server, SimMagnetometer) honours it.
  void set_silent(bool silent);
  bool silent() const;
  // Stuck: every reading repeats the counts and field of the last one produced (the first
  // is taken fresh if there was none), marked valid.
  void set_stuck(bool stuck);
  bool stuck() const;

 private:
  SensorTruth truth_;
  std::function<Vec3(double)> field_at_;
  std::function<double(double)> temperature_C_at_;
  mutable std::mutex mutex_;
  std::mt19937_64 rng_;
  std::normal_distribution<double> unit_normal_{0.0, 1.0};
  bool powered_ = true;
  std::uint64_t power_ups_ = 1;
  SensorSettings settings_;
  Vec3 delta_session_nT_{};
  int invalid_left_ = kInvalidAfterPulse;
  bool silent_ = false;
  bool stuck_ = false;
  std::optional<SensorReading> last_;
};

// The device side of fault edges (faults.hpp), shared by every consumer of a schedule.
// Coil: latch_fault, interlock_open, stop_server_heartbeat, and sensor_unplug (the DUT relay
// opens, so the controller's coil 0 shows it). Sensor: sensor_silent, sensor_stuck.
inline constexpr std::array kCoilDeviceFaults{FaultKind::latch_fault, FaultKind::interlock_open,
                                              FaultKind::stop_server_heartbeat,
                                              FaultKind::sensor_unplug};
inline constexpr std::array kSensorDeviceFaults{FaultKind::sensor_silent, FaultKind::sensor_stuck};
// Each returns false (and does nothing) for a kind that is not its own.
bool apply_coil_fault(CoilSystem& coil, const FaultEvent& event);
bool apply_sensor_fault(SensorModel& sensor, const FaultEvent& event);

// Builds the in-process world: one clock, one coil system, one sensor wired to its field (with
// the residual noise) and to the controller's DUT relay. The coil draws from `seed`, the
// sensor from `seed ^ kSensorSeedSalt`, so the two streams are distinct but reproducible.
// `faults` is the schedule of config.faults, shared with the servers of `bench sim`.
struct SimWorld {
  static constexpr std::uint64_t kSensorSeedSalt = 0x9E3779B97F4A7C15ull;
  static constexpr std::uint64_t kChamberSeedSalt = 0xC2B2AE3D27D4EB4Full;
  SimWorld(const SimConfig& config, instruments::Clock& clock);
  SimWorld(const SimWorld&) = delete;  // the wiring captures `this`
  SimWorld& operator=(const SimWorld&) = delete;
  instruments::Clock& clock;
  CoilSystem coil;
  // The chamber the sensor sits in; stopped, it holds the room's temperature.
  ChamberModel chamber;
  SensorModel sensor;
  std::shared_ptr<FaultSchedule> faults;
  // When set (before any reading), the sensor sees this field instead of the controller's: a
  // supply cage (supply_cage.hpp) takes the coils' place. The controller remains the DUT relay.
  std::function<Vec3(double t_s)> field_source;

  // Applies the coil and sensor device faults due at clock.now_s(). The in-process adapters
  // call it at the start of every call and at every reading's time, so on the virtual clock
  // a fault fires at the first adapter call (or reading) at or after its at_s. No Modbus
  // requests exist in process, so at_request faults fire here only if a server counts
  // requests on the same schedule.
  void apply_due_faults();
};

}  // namespace hb::sim
