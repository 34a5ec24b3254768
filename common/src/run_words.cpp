#include "hb/common/run_words.hpp"

#include <array>
#include <utility>

namespace hb::common {

namespace {

constexpr std::array<std::pair<RunStatus, const char*>, 5> kRunStatuses{{
    {RunStatus::running, "running"},
    {RunStatus::completed, "completed"},
    {RunStatus::failed, "failed"},
    {RunStatus::aborted, "aborted"},
    {RunStatus::interrupted, "interrupted"},
}};

constexpr std::array<std::pair<StepStatus, const char*>, 5> kStepStatuses{{
    {StepStatus::pending, "pending"},
    {StepStatus::running, "running"},
    {StepStatus::completed, "completed"},
    {StepStatus::failed, "failed"},
    {StepStatus::skipped, "skipped"},
}};

constexpr std::array<std::pair<EventKind, const char*>, 20> kEventKinds{{
    {EventKind::completed, "completed"},
    {EventKind::failed, "failed"},
    {EventKind::aborted, "aborted"},
    {EventKind::interrupted, "interrupted"},
    {EventKind::resumed, "resumed"},
    {EventKind::step_failed, "step_failed"},
    {EventKind::retry, "retry"},
    {EventKind::power_cycle, "power-cycle"},
    {EventKind::sensor_link, "sensor-link"},
    {EventKind::safe_state, "safe-state"},
    {EventKind::fault_reset, "fault-reset"},
    {EventKind::prompt, "prompt"},
    {EventKind::warning, "warning"},
    {EventKind::environment, "environment"},
    {EventKind::fit_failed, "fit_failed"},
    {EventKind::report_failed, "report_failed"},
    {EventKind::sync_failed, "sync_failed"},
    {EventKind::live_view, "live-view"},
    {EventKind::certificate, "certificate"},
    {EventKind::out_of_control, "out-of-control"},
}};

template <class E, std::size_t N>
const char* word(const std::array<std::pair<E, const char*>, N>& table, E e) {
  for (const auto& [value, text] : table)
    if (value == e) return text;
  return "unknown";
}

template <class E, std::size_t N>
std::optional<E> parse(const std::array<std::pair<E, const char*>, N>& table, std::string_view s) {
  for (const auto& [value, text] : table)
    if (s == text) return value;
  return std::nullopt;
}

}  // namespace

const char* to_string(RunStatus s) { return word(kRunStatuses, s); }
std::optional<RunStatus> run_status_from_string(std::string_view s) {
  return parse(kRunStatuses, s);
}
const char* to_string(StepStatus s) { return word(kStepStatuses, s); }
std::optional<StepStatus> step_status_from_string(std::string_view s) {
  return parse(kStepStatuses, s);
}
const char* to_string(EventKind k) { return word(kEventKinds, k); }
std::optional<EventKind> event_kind_from_string(std::string_view s) {
  return parse(kEventKinds, s);
}

}  // namespace hb::common
