#pragma once
// Time is injected, so a simulated run takes no time and a test controls it: everything below
// bench/ that waits or timestamps takes a Clock. The interface lives in instruments/ because both
// the drivers (timeouts) and the sequencer (settle, dwell) wait, and the sequencer depends on
// instruments, not the reverse.
#include <chrono>
#include <memory>
#include <string>

namespace hb::instruments {

class Clock {
 public:
  virtual ~Clock() = default;
  // Seconds on a monotonic time line that starts near 0 when the clock is made.
  virtual double now_s() const = 0;
  virtual void sleep_until(double t_s) = 0;
  void sleep_for(double dt_s) { sleep_until(now_s() + dt_s); }
  // Wall-clock time of `t_s` on this time line, as ISO-8601 UTC with milliseconds.
  virtual std::string wall_time_iso(double t_s) const = 0;
  // Whether a wait takes real time: true for the real clock and a paced one, whose runs a
  // person watches and may stop or kill mid-step; false for the plain virtual clock, whose
  // waits end at once and whose whole run is over in a fraction of a second.
  virtual bool waits_in_real_time() const = 0;
};

// A wall-clock time as ISO-8601 UTC with milliseconds ("2026-05-01T10:00:12.345Z"), the form
// of every stored and served time.
std::string iso_utc(std::chrono::system_clock::time_point tp);

// std::chrono::steady_clock; wall time anchored to system_clock at construction.
std::unique_ptr<Clock> make_real_clock();
// Starts at 0; sleep_until jumps. Wall time is anchored at the real time of construction, so
// stored timestamps remain meaningful.
std::unique_ptr<Clock> make_virtual_clock();
// A virtual clock that runs at most `speed` times faster than real time: a simulated run
// that can be watched (`--sim-speed`), or interrupted at a chosen moment.
std::unique_ptr<Clock> make_paced_clock(double speed);

}  // namespace hb::instruments
