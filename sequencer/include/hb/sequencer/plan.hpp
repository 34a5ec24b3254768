#pragma once
// A recipe expanded into a flat list of atomic steps (docs/recipes.md). The plan, not the
// recipe, is what runs, what is stored step by step, and what `resume` continues.
#include <cstddef>
#include <optional>
#include <string>
#include <vector>

#include "hb/calib/names.hpp"
#include "hb/instruments/magnetometer.hpp"
#include "hb/instruments/types.hpp"

namespace hb::sequencer {

using instruments::Vec3;

enum class StepKind { dwell, power_cycle, prompt, wait };

// What a prompt step may record: the ambient temperature, in °C.
inline constexpr const char* kAmbientTemperature = "ambient_temperature_C";
// What a dwell's samples are for. zero_field dwells feed B0, fit dwells the fits, validation
// dwells the Table-1 validation; check dwells are recorded only. The dwell roles are the
// calibration's own (calib::Role); `none` is every other kind of step.
enum class StepRole { none, zero_field, fit, check, validation };
std::optional<calib::Role> calib_role(StepRole r);

const char* to_string(StepKind k);
const char* to_string(StepRole r);
std::optional<StepKind> step_kind_from_string(const std::string& s);
std::optional<StepRole> step_role_from_string(const std::string& s);

// How a temperature plateau is reached and held (a `temperature` step, docs/recipes.md): the
// chamber ramps to setpoint_C; the air must then stay within ±within_C of it for stable_s,
// after which the DUT, which lags the air, is given dut_lag_s more. A soak that has not ended
// after max_s fails the run.
struct Soak {
  int plateau = 0;  // from 0, in the recipe's order
  int plateaus = 0;
  double setpoint_C = 0.0;
  double from_C = 0.0;  // where the ramp starts, for the estimate: the plateau before, or the room
  double ramp_C_per_min = 1.0;
  double within_C = 0.5;
  double stable_s = 600.0;
  double dut_lag_s = 0.0;
  double max_s = 0.0;
};

struct PlannedStep {
  std::size_t index = 0;  // position in the plan, from 0
  StepKind kind = StepKind::dwell;
  StepRole role = StepRole::none;
  std::string label;   // for people: "zero field, session 3/10", "x = 1500 nT"
  std::string source;  // JSON path of the recipe step it came from: "steps[1]"
  // dwell
  Vec3 field_nT{};
  double settle_s = 0.0;
  std::size_t samples = 0;  // valid samples to record
  double field_tolerance_nT = 0.0;
  int session = -1;  // zero-field session number from 0, else -1
  // The power session the step runs in, from 0: the steps before the plan's first power
  // cycle are in the run's first power-up (0), and each power cycle starts the next one (the
  // cycle itself counts in the session it starts). The sensor's offset is redrawn at every
  // power-up, so the session-referenced estimator pairs each sweep with its session's zero.
  int power_session = 0;
  double limit_per_axis_nT = 0.0;  // validation dwells
  // power_cycle
  double off_s = 0.0;
  double on_s = 0.0;
  // prompt
  std::string message;
  // What the prompt's answer records ("" nothing; "ambient_temperature_C": the lab's
  // temperature, which a certificate states among the conditions of the calibration).
  std::string record;
  // wait
  double wait_s = 0.0;
  // A wait that soaks the chamber at a plateau (recorded as a wait: the store's step kinds
  // are fixed); the steps of the plateau after it carry its number and temperature.
  std::optional<Soak> soak;
  int plateau = -1;
  std::optional<double> plateau_C;
};

struct SensorSpec {
  std::string model;  // "HMR2300R"
  double rate_hz = 10.0;
  instruments::OutputFormat format = instruments::OutputFormat::ascii;
};

struct Analysis {
  calib::Model model = calib::Model::paper;
  std::vector<calib::Model> compare;  // further models to fit and store
  // How intercepts are referenced: to the zero-field mean of the sweep's own power session,
  // or to B0 (the paper's eq. 8–10, to reproduce it).
  calib::Estimator estimator = calib::Estimator::session_referenced;
  // How the validate steps decide pass or fail against their limits: guarded acceptance
  // unless a validate step names another rule.
  calib::DecisionRule decision_rule = calib::DecisionRule::guarded;
  // The recipe's model, then the ones it compares: what a completed run fits.
  std::vector<calib::Model> models() const;
};

// What the bench adds to the times a recipe states, for the estimate of lab time
// (docs/recipes.md, "Estimated lab time"). The defaults describe a real bench: a coil
// controller whose field loop settles like the VMS-12's first-order lag, and an HMR2300 on
// its serial link, whose driver drops the invalid readings after a power-up while the field
// settles.
struct InstrumentTiming {
  double coil_tau_s = 0.3;  // time constant of the controller's field loop
  // Configuring the sensor (rate, format, offsets off: four write-enabled commands) and
  // stopping its stream (the line must fall quiet), as the HMR2300 driver does them.
  double sensor_configure_s = 0.06;
  double sensor_stop_s = 0.1;
  // Readings the first dwell after a power-up waits for beyond its samples: the sensor's
  // invalid readings, when nothing dropped them during the settle (the in-process sensor).
  std::size_t invalid_after_power_up = 0;
  // The chamber's air behind its working setpoint (first-order lag), for the soaks' estimate.
  double chamber_tau_s = 120.0;
  double room_C = 23.0;  // where a thermal run starts, and where its end brings the chamber
};

// The sequencer re-reads a readback that is not yet within tolerance this often, and its safe
// state waits (at most kSafeRampMax_s) for the field to fall within kSafeFieldTolerance_nT
// before the output drops. The estimate counts the same waits.
inline constexpr double kReadbackPoll_s = 0.1;
inline constexpr double kSafeFieldTolerance_nT = 10.0;
inline constexpr double kSafeRampMax_s = 5.0;
inline constexpr double kMaxExtraSettle_s = 10.0;

// The estimate of a plan's lab time, part by part: what the run's progress and ETA count
// down, what `bench check` prints and what the station shows before a run.
struct LabTimeEstimate {
  double start_s = 0.0;          // taking the bench over: the sensor configured
  std::vector<double> steps_s;   // per plan step (a prompt: 0, the operator's time unknown)
  std::vector<double> settle_s;  // of steps_s, the time before a dwell records (else 0)
  double end_s = 0.0;            // the safe state: the field ramped down, the stream stopped
  double total_s() const;
};

struct Plan {
  std::string recipe_name;
  std::string description;
  // "calibration": a run whose result is certified for its serial; "check": a run that
  // measures and validates but never stands as the serial's calibration.
  std::string purpose = "calibration";
  SensorSpec sensor;
  double max_field_nT = 0.0;
  Analysis analysis;
  std::vector<PlannedStep> steps;

  std::size_t total_samples() const;  // valid samples over all dwells
  // estimate_lab_time(*this, timing).total_s()
  double estimated_lab_time_s(const InstrumentTiming& timing = {}) const;
};

// The lab time of a soak: the ramp from `from_C` at its rate, the air's lag behind the ramp
// (rate × tau) decaying into the ±within band, the stable time and the DUT's allowance.
double soak_time_s(const Soak& soak, double chamber_tau_s);
// The chamber's way back to the room at a thermal run's end: `kChamberSafeBand_C` is how near
// the room the run's end waits for (at most kChamberSafeMax_s) before it stops the chamber.
inline constexpr double kChamberSafeBand_C = 2.0;
inline constexpr double kChamberSafeMax_s = 4.0 * 3600.0;
double chamber_return_s(double from_C, double to_C, double ramp_C_per_min, double chamber_tau_s);

// Per dwell: the settle time, or longer when the coils need longer to come within the
// dwell's tolerance of its field (the lag from the field before, as the run re-reads it),
// then its samples at the sensor's rate; per power cycle its off and on times plus stopping
// and configuring the sensor; every wait; and the start and the safe end around them.
LabTimeEstimate estimate_lab_time(const Plan& plan, const InstrumentTiming& timing = {});

}  // namespace hb::sequencer
