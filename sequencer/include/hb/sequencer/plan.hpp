#pragma once
// A recipe expanded into a flat list of atomic steps (docs/recipes.md). The plan, not the
// recipe, is what runs, what is stored step by step, and what `resume` continues.
#include <cstddef>
#include <optional>
#include <string>
#include <vector>

#include "hb/calib/fit.hpp"
#include "hb/instruments/magnetometer.hpp"
#include "hb/instruments/types.hpp"

namespace hb::sequencer {

using instruments::Vec3;

enum class StepKind { dwell, power_cycle, prompt, wait };
// What a dwell's samples are for. zero_field dwells feed B0, fit dwells the fits, validation
// dwells the Table-1 validation; check dwells are recorded only. The dwell roles are the
// calibration's own (calib::Role); `none` is every other kind of step.
enum class StepRole { none, zero_field, fit, check, validation };
std::optional<calib::Role> calib_role(StepRole r);

const char* to_string(StepKind k);
const char* to_string(StepRole r);
std::optional<StepKind> step_kind_from_string(const std::string& s);
std::optional<StepRole> step_role_from_string(const std::string& s);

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
  // wait
  double wait_s = 0.0;
};

struct SensorSpec {
  std::string model;  // "HMR2300R"
  double rate_hz = 10.0;
  instruments::OutputFormat format = instruments::OutputFormat::ascii;
};

struct Analysis {
  std::string model = "paper";       // paper | paper-no-b | affine
  std::vector<std::string> compare;  // further models to fit and store
  // How intercepts are referenced: "session-referenced" (to the zero-field mean of the sweep's
  // own power session) or "paper" (to B0, the paper's eq. 8–10, to reproduce it).
  std::string estimator = "session-referenced";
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

  std::size_t total_samples() const;    // valid samples over all dwells
  double estimated_lab_time_s() const;  // settle + dwell + power cycles + waits
};

}  // namespace hb::sequencer
