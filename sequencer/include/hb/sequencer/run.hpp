#pragma once
// The run state machine: executes a Plan on the instruments, step by step, and reports every
// step and sample to an observer (the bench stores them and shows progress). On every end,
// normal or not, it leaves the bench safe: field at zero, output off, watchdog disarmed; only
// then does it tell the observer how the run ended.
#include <atomic>
#include <chrono>
#include <cstddef>
#include <functional>
#include <optional>
#include <string>
#include <vector>

#include "hb/common/run_words.hpp"
#include "hb/instruments/chamber.hpp"
#include "hb/instruments/clock.hpp"
#include "hb/instruments/coil_controller.hpp"
#include "hb/instruments/magnetometer.hpp"
#include "hb/instruments/power_switch.hpp"
#include "hb/sequencer/plan.hpp"

namespace hb::sequencer {

struct Instruments {
  instruments::CoilController& coil;
  instruments::Magnetometer& magnetometer;
  instruments::PowerSwitch* power;  // nullptr: no DUT power switching ("none")
  instruments::Clock& clock;
  instruments::Chamber* chamber = nullptr;  // nullptr: no chamber (a recipe's plateaus are refused)
};

// Where a soak stands, for a live view: the chamber's reading and how far the soak has come.
struct SoakProgress {
  instruments::ChamberReading reading;
  double setpoint_C = 0.0;
  std::string phase;          // "ramping", "stabilising", "stable", "DUT allowance"
  double stable_for_s = 0.0;  // how long the air has been within the band so far
  double fraction = 0.0;      // of the soak's estimate, 0..1
};

struct Progress {
  std::size_t step_index = 0;  // the step in progress
  std::size_t step_count = 0;
  std::string label;
  double fraction = 0.0;  // of the estimated lab time, 0..1
  double eta_s = 0.0;     // estimated lab time left, the safe end included
};

// Everything the runner tells the outside world. Calls come from the runner's thread, in order.
class RunObserver {
 public:
  virtual ~RunObserver() = default;
  virtual void step_started(const PlannedStep& step, const std::optional<Vec3>& readback_nT) = 0;
  // Readings of a dwell, in order, valid and invalid alike (invalid ones do not count).
  virtual void samples(const PlannedStep& step,
                       const std::vector<instruments::MagSample>& batch) = 0;
  virtual void step_completed(const PlannedStep& step, const std::optional<Vec3>& readback_nT) = 0;
  virtual void step_failed(const PlannedStep& step, const std::string& reason) = 0;
  virtual void event(common::EventKind kind, const std::string& message) = 0;
  // A condition of the calibration the run recorded, as a number and its log entry: the
  // ambient temperature in °C a prompt asked for. Logged as an `environment` event unless an
  // observer keeps the number too.
  virtual void environment(double /*celsius*/, const std::string& message) {
    event(common::EventKind::environment, message);
  }
  virtual void progress(const Progress& p) = 0;
  // Every poll of the chamber during a soak (about every RunOptions::chamber_poll_s).
  virtual void soak_progress(const PlannedStep& /*step*/, const SoakProgress& /*p*/) {}
  // A dwell of a plateau: the chamber's air and DUT probe, each the mean of its readings at
  // the dwell's start and end. Called before step_completed.
  virtual void dwell_temperature(const PlannedStep& /*step*/, double /*air_C*/, double /*dut_C*/) {}
};

// An operator's answer to a prompt step: it is recorded as the step's `prompt` event with who
// answered and when, so the run log shows that a person confirmed it.
struct PromptAnswer {
  bool proceed = false;  // false: declined, the run aborts
  std::string answer;    // what they answered ("" for a plain go-ahead)
  std::string by;        // who answered ("" when nobody said)
  std::string at;        // when, ISO 8601 UTC wall time
};

// An answer read as a temperature in °C: "22.5", "22,5", "22.5 C" or "22.5 °C", within
// -40..85 °C (what the bench's instruments are made for); nothing otherwise.
std::optional<double> parse_temperature_C(const std::string& answer);
// The run log's entry (kind `environment`) of a recorded temperature:
// "ambient temperature 22.5 °C (answered by A. Tech at 2026-01-05T09:00:00.000Z)".
std::string ambient_temperature_event(double celsius, const PromptAnswer& a);

struct RunOptions {
  std::size_t first_step = 0;                                   // resume point
  bool assume_yes = false;                                      // answer prompts (unattended runs)
  std::function<PromptAnswer(const std::string& message)> ask;  // a prompt
  const std::atomic<bool>* stop_requested = nullptr;            // Ctrl-C / SIGTERM / Abort
  // Why the stop was asked for, for the run's reason; "stopped by the operator (signal)"
  // when not given.
  std::function<std::string()> stop_reason;
  // What the bench adds to the recipe's times: the progress and its ETA count it down.
  InstrumentTiming timing;
  double read_timeout_s = 2.0;          // no reading for this long: the sensor is silent
  std::size_t max_invalid_streak = 20;  // consecutive invalid readings within a dwell
  // A failed read is retried after restarting the sensor stream (a late reply, one bad frame,
  // a sensor that fell back to polled mode): at most this often per dwell and per run. Each
  // retry is a `retry` event; a second failure in the same dwell ends the run.
  std::size_t max_read_retries_per_step = 1;
  std::size_t max_read_retries = 3;
  // Extra time granted beyond settle_s for the readback to come within tolerance.
  double max_extra_settle_s = kMaxExtraSettle_s;
  // A stuck sensor repeats its output exactly, whatever the field does; a quiet sensor in a
  // steady field may repeat it for ever (a zero-field session of a sensor quieter than a count),
  // so only a field change can tell them apart. The run ends when every valid reading since a
  // change of the setpoint by at least min_field_change_counts counts (on some axis, from the
  // setpoint of the streak's first reading) has repeated the counts of the reading before it,
  // max_identical_readings times. A working HMR2300's gain is near 1, so such a change moves
  // the output of that axis by at least 5 counts even at a gain of 0.5. Why 10, for a false
  // alarm below 1e-6 over a paper run (about 45 setpoint changes): that axis repeats one count
  // k across the change with probability p_k(μ)·p_k(μ + Δ)^N for Gaussian noise of any σ,
  // p_k(m) the probability of count k about a mean m; over σ and the offset of μ within a count,
  // its largest value for Δ = 5 counts is 9.7e-7 at N = 6, 4.9e-8 at N = 8 and below 3e-9 at
  // N = 10, so 45 changes give < 1.4e-7 whatever the other two axes do. At 10 Hz that is 1 s.
  std::size_t max_identical_readings = 10;
  double min_field_change_counts = 10.0;
  // The controller's server heartbeat (IR 20, +1 per 10 ms control cycle) must change
  // between two status reads at least this far apart on the run's clock, or the controller
  // is taken for stopped. The status is read once per sample batch (about 1 s of readings)
  // and at least every status_period_s while waiting.
  double heartbeat_min_interval_s = 0.1;
  double status_period_s = 1.0;
  std::chrono::milliseconds watchdog{2000};
  // The chamber during a soak: read this often (or four times within a shorter stable time,
  // but at most once a second); and where the run's end (or abort) leaves it,
  // stopped, after waiting (at most kChamberSafeMax_s) for its air to come within
  // kChamberSafeBand_C of it.
  double chamber_poll_s = 10.0;
  double chamber_safe_C = 23.0;
};

enum class RunOutcome { completed, aborted, failed };
// The status the outcome leaves the run in, and the kind of the log entry that says so.
common::RunStatus run_status(RunOutcome o);
common::EventKind event_kind(RunOutcome o);

struct RunResult {
  RunOutcome outcome = RunOutcome::completed;
  std::string reason;  // empty when completed
  std::size_t steps_completed = 0;
  std::size_t retries = 0;  // read retries that were needed (each also an event)
};

// Runs `plan` from options.first_step. Never throws: an instrument failure, or any other error
// (the observer's store included), ends the run `failed` with the cause; a stop request or a
// declined prompt ends it `aborted`. Either way the safe state comes first, then
// step_failed() for the step in progress and an event named after the outcome; a failure of
// those calls is added to the reason. The last event is always `safe-state`, saying what the
// coil controller reports at the end; a `sensor-link` event before it tallies the sensor's
// frames and bad frames. The watchdog stays armed when the output could not be switched off,
// so the controller still drops it once the feeding stops.
RunResult run_plan(const Plan& plan, const Instruments& bench, RunObserver& observer,
                   const RunOptions& options);

// The largest |component| the plan commands (for the controller-limit check before a run).
double max_commanded_nT(const Plan& plan);

}  // namespace hb::sequencer
