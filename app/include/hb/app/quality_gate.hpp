#pragma once
// The bench watched by its check standards (docs/quality.md): while the latest run of a check
// standard breaks a rule the station gates on (`station.gate_rules`, rule 1 alone by
// default), a calibration of any other serial is refused
// unless someone accepts it, with a reason, on the record; a check standard not run for
// `station.check_interval_days` is reported overdue.
#include <optional>
#include <string>
#include <vector>

#include "hb/analysis/station_profile.hpp"
#include "hb/common/errors.hpp"
#include "hb/db/reader.hpp"

namespace hb::app {

struct OutOfControl {
  std::string serial;     // the check standard
  std::string parameter;  // B0_x_nT, …
  std::string rule;       // "1", "2", "3", "4", "trend", "ewma", "mr"
  int64_t run = 0;        // its latest run, which breaks the rule
};

struct GateState {
  std::vector<OutOfControl> out_of_control;
  std::vector<std::string> overdue;  // "check standard CHK-1 last run 2026-11-02 (46 days ago)"
  std::vector<std::string> never_run;
  bool open() const { return out_of_control.empty(); }
};

// The rule's words: "1 (a point beyond 3σ)".
std::string rule_text(const std::string& rule);
// "check standard CHK-1 is out of control: B0_x_nT breaks rule 1 (a point beyond 3σ) at run 21"
std::string describe(const OutOfControl& o);

// Every check standard of `station`, charted from `store`, at `now_iso`.
GateState gate_state(db::RunReader& store, const analysis::StationProfile& station,
                     const std::string& now_iso);

// A calibration refused by the gate: an InputError (exit status 2) naming what is out of
// control and how to go ahead regardless.
class OutOfControlError : public common::InputError {
 public:
  using common::InputError::InputError;
};

}  // namespace hb::app
