#include "hb/report/verdict.hpp"

namespace hb::report {

std::string_view verdict_word(Verdict v) {
  switch (v) {
    case Verdict::pass:
      return "PASS";
    case Verdict::fail:
      return "FAIL";
    case Verdict::conditional_pass:
      return "CONDITIONAL PASS";
    case Verdict::conditional_fail:
      return "CONDITIONAL FAIL";
    case Verdict::not_validated:
      return "NOT VALIDATED";
    case Verdict::no_fit:
      return "NO FIT";
    case Verdict::not_completed:
      return "NOT COMPLETED";
  }
  return "NOT COMPLETED";
}

Verdict acceptance_verdict(bool passed) { return passed ? Verdict::pass : Verdict::fail; }

Verdict decision_verdict(analysis::Decision d, bool passed) {
  switch (d) {
    case analysis::Decision::pass:
      return Verdict::pass;
    case analysis::Decision::fail:
      return Verdict::fail;
    case analysis::Decision::conditional:
      break;
  }
  return passed ? Verdict::conditional_pass : Verdict::conditional_fail;
}

Verdict run_verdict(common::RunStatus status, bool fitted, std::optional<bool> passed) {
  if (status != common::RunStatus::completed) return Verdict::not_completed;
  if (!fitted) return Verdict::no_fit;
  if (!passed) return Verdict::not_validated;
  return acceptance_verdict(*passed);
}

Verdict run_verdict(const db::RunSummary& r) {
  return run_verdict(r.status, r.model.has_value(), r.passed);
}

Verdict run_verdict(db::RunReader& store, int64_t run_id) {
  const auto run = store.run(run_id);
  if (!run) return Verdict::not_completed;
  // The primary model is the first fitted, as the listing's.
  const auto fits = store.fits(run_id);
  std::optional<bool> passed;
  if (!fits.empty())
    if (const auto v = store.latest_validation(run_id, fits.front().model)) passed = v->passed;
  return run_verdict(run->status, !fits.empty(), passed);
}

}  // namespace hb::report
