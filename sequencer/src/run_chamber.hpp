#pragma once
// What the run state machine does with the chamber (run.cpp keeps the coils and the sensor):
// check a plan's plateaus against the chamber's range, soak a plateau, and bring the chamber
// back to a safe temperature at the end. Internal to the sequencer.
#include <functional>
#include <optional>
#include <string>
#include <utility>

#include "hb/sequencer/run.hpp"

namespace hb::sequencer::detail {

std::string fmt_C(double t_C);  // "-20.0 °C"

// Why the plan's plateaus cannot run on `chamber`, if they cannot.
std::optional<std::string> chamber_range_problem(const Plan& plan, instruments::Chamber& chamber);

// The soak of the plateau a run resumed at `first_step` is inside, if it is inside one (and
// not at its soak): that plateau is soaked again before its steps go on.
const PlannedStep* plateau_to_soak_again(const Plan& plan, std::size_t first_step);

struct SoakHooks {
  std::function<void()> check_stop;             // throws when the run is to stop
  std::function<void(double dt_s)> wait;        // waits, checking the coils meanwhile
  std::function<void(double done_s)> progress;  // the soak's estimated time spent; may be empty
};

// Ramps the chamber to `soak`'s plateau and holds it until the air stayed within the band for
// the stable time, then gives the DUT its allowance; an `environment` event then says how it
// went. Returns why it failed (an alarm, a stopped chamber, the timeout), or nothing.
std::optional<std::string> soak_chamber(const PlannedStep& soak, instruments::Chamber& chamber,
                                        instruments::Clock& clock, RunObserver& observer,
                                        const RunOptions& options, double estimate_s,
                                        const SoakHooks& hooks);

// The chamber back to options.chamber_safe_C, then stopped: cold parts opened to the room
// gather condensation, hot ones burn a hand. Bounded in lab time (kChamberSafeMax_s); what
// was done, or why it failed, as a safe-state note.
std::pair<common::EventKind, std::string> chamber_safe(instruments::Chamber& chamber,
                                                       instruments::Clock& clock,
                                                       const RunOptions& options);

}  // namespace hb::sequencer::detail
