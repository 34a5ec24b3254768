#include "hb/report/verdict.hpp"

namespace hb::report {

std::string_view verdict_word(Verdict v) {
  switch (v) {
    case Verdict::pass:
      return analysis::headline(analysis::Decision::pass);
    case Verdict::fail:
      return analysis::headline(analysis::Decision::fail);
    case Verdict::conditional_pass:
      return analysis::headline(analysis::Decision::conditional_pass);
    case Verdict::conditional_fail:
      return analysis::headline(analysis::Decision::conditional_fail);
    case Verdict::not_validated:
      return "NOT VALIDATED";
    case Verdict::no_fit:
      return "NO FIT";
    case Verdict::not_completed:
      return "NOT COMPLETED";
  }
  return "NOT COMPLETED";
}

Verdict decision_verdict(analysis::Decision d) {
  switch (d) {
    case analysis::Decision::pass:
      return Verdict::pass;
    case analysis::Decision::conditional_pass:
      return Verdict::conditional_pass;
    case analysis::Decision::conditional_fail:
      return Verdict::conditional_fail;
    case analysis::Decision::fail:
      break;
  }
  return Verdict::fail;
}

Verdict run_verdict(common::RunStatus status, bool fitted,
                    std::optional<analysis::Decision> decision) {
  if (status != common::RunStatus::completed) return Verdict::not_completed;
  if (!fitted) return Verdict::no_fit;
  if (!decision) return Verdict::not_validated;
  return decision_verdict(*decision);
}

Verdict run_verdict(const db::RunSummary& r) {
  return run_verdict(r.status, r.model.has_value(),
                     r.decision ? analysis::decision_from_string(*r.decision) : std::nullopt);
}

Verdict run_verdict(db::RunReader& store, int64_t run_id) {
  const auto run = store.run(run_id);
  if (!run) return Verdict::not_completed;
  // The primary model is the first fitted, as the listing's.
  const auto fits = store.fits(run_id);
  std::optional<analysis::Decision> decision;
  if (!fits.empty())
    if (const auto v = store.latest_validation(run_id, fits.front().model))
      decision = analysis::decision_from_string(v->decision);
  return run_verdict(run->status, !fits.empty(), decision);
}

}  // namespace hb::report
