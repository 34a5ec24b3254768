#pragma once
// A recipe's plan as data, before anything moves: what `bench check --json` prints and what
// the station shows before a run starts.
#include <optional>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "hb/app/configuration.hpp"
#include "hb/app/session.hpp"

namespace hb::app {

// {"recipe", "file", "description", "sensor", "steps": [...], "total_samples", "lab_time_s",
//  "analysis", "predicted"}. `config` is the bench the plan would run on; "predicted" holds
// the uncertainties and validation RMS error its design should give on it (calib::predict).
nlohmann::json plan_summary(const RecipeFile& recipe, const Configuration& config);

// What a technician should know before the run, in words (also the summary's "warnings"): the
// recipe steps whose readings would come within 10 % of the sensor's full scale, where the
// sensor's offset (the simulated sensor's truth; on a real bench nothing but the levels) and
// four σ of its noise and power-up spread are added to each field the step sets.
std::vector<std::string> plan_warnings(const sequencer::Plan& plan, const Configuration& config);

// Why the coils' settling would bias the fit more than its noise, or nothing: for each
// zero-field and fit dwell, the tail of the first-order lag (the bench's coil τ) that the jump
// from the field before leaves in the dwell's mean after its settle (as the lab-time estimate
// counts it, the wait for the readback included), against the dwell mean's predicted
// uncertainty on the bench of `config`. Names the first such step, the settle it has and the
// settle it needs.
std::optional<std::string> settling_shortfall(const sequencer::Plan& plan,
                                              const Configuration& config);

}  // namespace hb::app
