#pragma once
// A verdict as people read it: the words the terminal, the listing and every report format
// print come from verdict_word() alone, and what a run's, a validation's or a vector's verdict
// is comes from the functions below it, so the words and their source each live in one place.
#include <cstddef>
#include <cstdint>
#include <optional>
#include <string_view>

#include "hb/analysis/document.hpp"
#include "hb/common/run_words.hpp"
#include "hb/db/reader.hpp"

namespace hb::report {

enum class Verdict {
  pass,
  fail,
  conditional_pass,  // passes, but the limit lies within the uncertainty
  conditional_fail,  // fails, but the limit lies within the uncertainty
  not_validated,     // fitted, but the recipe has no validation steps
  no_fit,            // completed, but no model could be fitted
  not_completed,     // failed, aborted, interrupted or still running
};

// "PASS", "FAIL", "CONDITIONAL PASS", "CONDITIONAL FAIL", "NOT VALIDATED", "NO FIT",
// "NOT COMPLETED".
std::string_view verdict_word(Verdict v);
// The columns the longest word takes: layouts keep room for any of them.
inline constexpr std::size_t kVerdictWidth = 16;

// The validation's decision under its rule, one to one.
Verdict decision_verdict(analysis::Decision d);
// A run's: its status, whether a model was fitted, and the decision of its primary model's
// latest validation (none: not validated).
Verdict run_verdict(common::RunStatus status, bool fitted,
                    std::optional<analysis::Decision> decision);
Verdict run_verdict(const db::RunSummary& r);
// The stored run's (NOT COMPLETED for a run not stored).
Verdict run_verdict(db::RunReader& store, int64_t run_id);

}  // namespace hb::report
