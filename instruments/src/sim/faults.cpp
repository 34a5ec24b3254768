#include "hb/sim/faults.hpp"

#include <algorithm>
#include <array>

namespace hb::sim {

namespace {

constexpr std::array kKinds{
    FaultKind::drop_connection,       FaultKind::late_reply,        FaultKind::modbus_exception,
    FaultKind::refuse_connections,    FaultKind::latch_fault,       FaultKind::interlock_open,
    FaultKind::stop_server_heartbeat, FaultKind::sensor_silent,     FaultKind::sensor_garbage,
    FaultKind::sensor_truncated,      FaultKind::sensor_flip_bytes, FaultKind::sensor_stuck,
    FaultKind::sensor_unplug,
};

bool among(std::span<const FaultKind> kinds, FaultKind k) {
  return std::find(kinds.begin(), kinds.end(), k) != kinds.end();
}

}  // namespace

const char* to_string(FaultKind kind) {
  switch (kind) {
    case FaultKind::drop_connection:
      return "drop_connection";
    case FaultKind::late_reply:
      return "late_reply";
    case FaultKind::modbus_exception:
      return "modbus_exception";
    case FaultKind::refuse_connections:
      return "refuse_connections";
    case FaultKind::latch_fault:
      return "latch_fault";
    case FaultKind::interlock_open:
      return "interlock_open";
    case FaultKind::stop_server_heartbeat:
      return "stop_server_heartbeat";
    case FaultKind::sensor_silent:
      return "sensor_silent";
    case FaultKind::sensor_garbage:
      return "sensor_garbage";
    case FaultKind::sensor_truncated:
      return "sensor_truncated";
    case FaultKind::sensor_flip_bytes:
      return "sensor_flip_bytes";
    case FaultKind::sensor_stuck:
      return "sensor_stuck";
    case FaultKind::sensor_unplug:
      return "sensor_unplug";
  }
  return "unknown";
}

std::optional<FaultKind> fault_kind_from_string(std::string_view name) {
  for (const FaultKind k : kKinds) {
    if (name == to_string(k)) return k;
  }
  return std::nullopt;
}

std::span<const FaultKind> all_fault_kinds() { return kKinds; }

bool is_per_request(FaultKind kind) {
  return kind == FaultKind::drop_connection || kind == FaultKind::late_reply ||
         kind == FaultKind::modbus_exception;
}

bool takes_count(FaultKind kind) {
  return is_per_request(kind) || kind == FaultKind::sensor_truncated ||
         kind == FaultKind::sensor_flip_bytes;
}

bool takes_duration(FaultKind kind) {
  return kind == FaultKind::sensor_silent || kind == FaultKind::sensor_stuck ||
         kind == FaultKind::refuse_connections;
}

FaultSchedule::FaultSchedule(std::vector<FaultSpec> faults)
    : faults_(std::move(faults)), progress_(faults_.size()) {}

bool FaultSchedule::armed_locked(const FaultSpec& f, double now_s) const {
  if (f.at_request) return requests_ >= *f.at_request;
  return f.at_s && now_s >= *f.at_s;
}

std::vector<FaultSpec> FaultSchedule::on_request(double now_s) {
  std::lock_guard lock(mutex_);
  ++requests_;
  std::vector<FaultSpec> out;
  for (std::size_t i = 0; i < faults_.size(); ++i) {
    const FaultSpec& f = faults_[i];
    Progress& p = progress_[i];
    if (!is_per_request(f.kind) || p.fired >= f.count || !armed_locked(f, now_s)) continue;
    ++p.fired;
    out.push_back(f);
  }
  return out;
}

std::uint64_t FaultSchedule::requests() const {
  std::lock_guard lock(mutex_);
  return requests_;
}

std::vector<FaultEvent> FaultSchedule::take_due(std::span<const FaultKind> kinds, double now_s) {
  std::lock_guard lock(mutex_);
  std::vector<FaultEvent> out;
  for (std::size_t i = 0; i < faults_.size(); ++i) {
    const FaultSpec& f = faults_[i];
    Progress& p = progress_[i];
    if (is_per_request(f.kind) || !among(kinds, f.kind)) continue;
    if (!p.started && armed_locked(f, now_s)) {
      p.started = true;
      p.started_s = now_s;
      ++p.fired;
      out.push_back({f, true});
    }
    // Checked in the same turn, so a zero-length for_s still ends after it starts.
    if (p.started && !p.ended && f.for_s && now_s >= p.started_s + *f.for_s) {
      p.ended = true;
      ++p.fired;
      out.push_back({f, false});
    }
  }
  return out;
}

std::optional<double> FaultSchedule::next_due_s(std::span<const FaultKind> kinds) const {
  std::lock_guard lock(mutex_);
  std::optional<double> next;
  const auto consider = [&](double t) { next = next ? std::min(*next, t) : t; };
  for (std::size_t i = 0; i < faults_.size(); ++i) {
    const FaultSpec& f = faults_[i];
    const Progress& p = progress_[i];
    if (is_per_request(f.kind) || !among(kinds, f.kind)) continue;
    if (!p.started && f.at_s) consider(*f.at_s);
    if (p.started && !p.ended && f.for_s) consider(p.started_s + *f.for_s);
  }
  return next;
}

std::uint64_t FaultSchedule::fired(std::size_t index) const {
  std::lock_guard lock(mutex_);
  return index < progress_.size() ? progress_[index].fired : 0;
}

}  // namespace hb::sim
