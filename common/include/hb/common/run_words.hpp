#pragma once
// The words of a run's record that every part shares, each an enum with its one string form:
// what a run's status is, and what kind of entry its log holds. The store keeps the words,
// the API and the reports show them, and the code compares the enums.
#include <optional>
#include <string_view>

namespace hb::common {

enum class RunStatus { running, completed, failed, aborted, interrupted };
// "running", "completed", "failed", "aborted", "interrupted".
const char* to_string(RunStatus s);
std::optional<RunStatus> run_status_from_string(std::string_view s);

enum class StepStatus { pending, running, completed, failed, skipped };
const char* to_string(StepStatus s);
std::optional<StepStatus> step_status_from_string(std::string_view s);

// The kinds of a run's log entries (docs/storage.md lists when each is logged).
enum class EventKind {
  completed,       // not logged: a completed run needs no entry; kept for the outcome's word
  failed,          // the run failed, with the reason
  aborted,         // the run was aborted, with the reason
  interrupted,     // a command found the run's process dead
  resumed,         // `bench resume` continued the run
  step_failed,     // a step failed
  retry,           // a failed read was retried after restarting the sensor stream
  power_cycle,     // the DUT's power was switched off and on (or on, when it was off)
  sensor_link,     // at every end: frames, bad frames and resyncs of the sensor link
  safe_state,      // at every end: what was done to make the bench safe
  fault_reset,     // a watchdog fault left by an earlier host was cleared
  prompt,          // a prompt was answered
  warning,         // something the operator should know
  environment,     // a recorded condition of the calibration (the ambient temperature)
  fit_failed,      // the fit of a completed run failed
  report_failed,   // the reports could not be written
  sync_failed,     // the sync to the central store failed
  live_view,       // a live view failed and was dropped
  certificate,     // the run's certificate was drafted, approved or amended, by whom
  out_of_control,  // the run went ahead while a check standard was out of control: who, why
};
// "failed", "step_failed", "sensor-link", "safe-state", "fault-reset", "live-view", ...: the
// words the store has always held (some with a hyphen, some with an underscore).
const char* to_string(EventKind k);
std::optional<EventKind> event_kind_from_string(std::string_view s);

}  // namespace hb::common
