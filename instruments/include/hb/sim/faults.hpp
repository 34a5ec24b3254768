#pragma once
// Scheduled fault injection for the simulators (docs/simulation.md, "Faults a test can
// inject"), configured in the "faults" array of the "sim" object (config.hpp).
//
// A fault is armed by exactly one trigger: `at_request` (the N-th Modbus request the coil
// server receives, counting from 1) or `at_s` (seconds on the simulator's clock).
// - Per-request faults (drop_connection, late_reply, modbus_exception) then act on `count`
//   requests: the triggering one and the next count - 1 (at_request), or the first `count`
//   requests at or after at_s.
// - Every other fault has a start edge when armed and, with `for_s`, an end edge for_s
//   seconds later (sensor_silent, sensor_stuck, refuse_connections); without for_s it lasts
//   for good. sensor_truncated and sensor_flip_bytes spend their `count` on frames.
// Several consumers share one schedule (the Modbus server, the pty sensor, the in-process
// world); each edge is handed out exactly once, to whichever consumer asks first, so
// consumers whose kinds overlap never apply a fault twice.
#include <cstdint>
#include <mutex>
#include <optional>
#include <span>
#include <string>
#include <string_view>
#include <vector>

namespace hb::sim {

enum class FaultKind {
  // Coil controller transport (only behind the Modbus server).
  drop_connection,     // close the client's socket at that request, no reply
  late_reply,          // sleep delay_ms before replying
  modbus_exception,    // reply exception `code` instead; the request is not carried out
  refuse_connections,  // close the listener and every client; for_s or for good
  // Coil controller device.
  latch_fault,            // CoilSystem::latch_fault(bits): output drops
  interlock_open,         // the door opens: ramp to zero, output off, fault bit 4
  stop_server_heartbeat,  // IR 20 stops incrementing
  // Sensor.
  sensor_silent,      // no output, commands ignored; for_s or for good
  sensor_garbage,     // `bytes` sent once, between frames
  sensor_truncated,   // the next `count` frames lose their second half (CR kept)
  sensor_flip_bytes,  // one byte flipped in each of the next `count` frames
  sensor_stuck,       // every reading repeats the last one exactly; for_s or for good
  sensor_unplug,      // DUT power off through the controller's relay
};

const char* to_string(FaultKind kind);
std::optional<FaultKind> fault_kind_from_string(std::string_view name);
std::span<const FaultKind> all_fault_kinds();
bool is_per_request(FaultKind kind);  // drop_connection, late_reply, modbus_exception
bool takes_count(FaultKind kind);     // the per-request ones, sensor_truncated, sensor_flip_bytes
bool takes_duration(FaultKind kind);  // sensor_silent, sensor_stuck, refuse_connections

struct FaultSpec {
  FaultKind kind = FaultKind::drop_connection;
  std::optional<std::uint64_t> at_request;  // exactly one trigger
  std::optional<double> at_s;
  std::uint64_t count = 1;
  std::optional<double> for_s;  // nullopt: for good
  std::uint16_t bits = 0;       // latch_fault: fault bits (IR 19)
  int delay_ms = 0;             // late_reply
  int code = 0;                 // modbus_exception: 1-11
  std::string bytes;            // sensor_garbage
};

struct FaultEvent {
  FaultSpec fault;
  bool starts = true;  // false: the fault's for_s is over, undo it
};

class FaultSchedule {
 public:
  FaultSchedule() = default;
  explicit FaultSchedule(std::vector<FaultSpec> faults);
  FaultSchedule(const FaultSchedule&) = delete;
  FaultSchedule& operator=(const FaultSchedule&) = delete;

  const std::vector<FaultSpec>& faults() const { return faults_; }
  std::size_t size() const { return faults_.size(); }

  // Counts the Modbus request just received (its number is requests() afterwards) and
  // returns the per-request faults that act on it, each spending one of its `count`.
  std::vector<FaultSpec> on_request(double now_s);
  std::uint64_t requests() const;

  // The edges, among `kinds`, of the faults that are not per-request and are due at `now_s`
  // and the current request count; each edge is returned once, ever.
  std::vector<FaultEvent> take_due(std::span<const FaultKind> kinds, double now_s);
  // The earliest time at which an edge among `kinds` not yet taken falls due by time
  // (at_s starts, for_s ends); nullopt when none. For servers that must act without traffic.
  std::optional<double> next_due_s(std::span<const FaultKind> kinds) const;

  // How many times fault `index` (in faults() order) has acted: requests for per-request
  // faults, edges for the others.
  std::uint64_t fired(std::size_t index) const;

 private:
  struct Progress {
    std::uint64_t fired = 0;
    bool started = false;
    bool ended = false;
    double started_s = 0.0;
  };
  bool armed_locked(const FaultSpec& f, double now_s) const;

  std::vector<FaultSpec> faults_;
  mutable std::mutex mutex_;
  std::vector<Progress> progress_;
  std::uint64_t requests_ = 0;
};

}  // namespace hb::sim
