// What a document decides: the decision of a validation vector under the stated rule, and
// the figures every format shows of a fit.
#include "hb/analysis/document.hpp"

#include <algorithm>
#include <cmath>

namespace hb::analysis {

ParameterFigures expanded_or_2sigma(const FitSummary& f) {
  if (f.expanded) return *f.expanded;
  ParameterFigures u;
  u.B0_nT = 2.0 * f.B0_sigma_nT;
  u.b_nT = 2.0 * f.b_sigma_nT;
  u.b_ij_nT = 2.0 * f.b_ij_sigma_nT;
  u.A = 2.0 * f.A_sigma;
  return u;
}

std::string describe(calib::DecisionRule rule) {
  switch (rule) {
    case calib::DecisionRule::guarded:
      return "guarded acceptance (ILAC-G8, binary, guard band w = U at 95 %): pass when every "
             "|e_i| + U_i <= limit, fail otherwise";
    case calib::DecisionRule::simple:
      return "simple acceptance (ILAC-G8, binary, no guard band): pass when every |e_i| <= "
             "limit, fail otherwise; U is stated but not applied";
    case calib::DecisionRule::non_binary:
      return "non-binary acceptance (ILAC-G8, guard band w = U at 95 %): pass when every "
             "|e_i| + U_i <= limit, conditional pass when |e_i| <= limit, conditional fail "
             "when |e_i| - U_i <= limit, fail otherwise";
  }
  return "unknown rule";
}

const char* to_string(Decision d) {
  switch (d) {
    case Decision::pass:
      return "pass";
    case Decision::conditional_pass:
      return "conditional_pass";
    case Decision::conditional_fail:
      return "conditional_fail";
    case Decision::fail:
      return "fail";
  }
  return "unknown";
}

const char* headline(Decision d) {
  switch (d) {
    case Decision::pass:
      return "PASS";
    case Decision::conditional_pass:
      return "CONDITIONAL PASS";
    case Decision::conditional_fail:
      return "CONDITIONAL FAIL";
    case Decision::fail:
      return "FAIL";
  }
  return "UNKNOWN";
}

bool conforms(Decision d) { return d == Decision::pass || d == Decision::conditional_pass; }

std::optional<Decision> decision_from_string(std::string_view s) {
  for (const auto d :
       {Decision::pass, Decision::conditional_pass, Decision::conditional_fail, Decision::fail})
    if (s == to_string(d)) return d;
  return std::nullopt;
}

namespace {
Decision decide_axis(calib::DecisionRule rule, double e, std::optional<double> U, double limit) {
  switch (rule) {
    case calib::DecisionRule::simple:
      return e <= limit ? Decision::pass : Decision::fail;
    case calib::DecisionRule::guarded:
      return U && e + *U <= limit ? Decision::pass : Decision::fail;
    case calib::DecisionRule::non_binary:
      if (!U) return e <= limit ? Decision::conditional_pass : Decision::conditional_fail;
      if (e + *U <= limit) return Decision::pass;
      if (e <= limit) return Decision::conditional_pass;
      if (e - *U <= limit) return Decision::conditional_fail;
      return Decision::fail;
  }
  return Decision::fail;
}
}  // namespace

Decision decide(calib::DecisionRule rule, const Vec3& error_nT, const std::optional<Vec3>& U_nT,
                double limit_per_axis_nT) {
  Decision worst = Decision::pass;
  for (int i = 0; i < 3; ++i) {
    const std::optional<double> U = U_nT ? std::optional<double>((*U_nT)(i)) : std::nullopt;
    worst = std::max(worst, decide_axis(rule, std::abs(error_nT(i)), U, limit_per_axis_nT));
  }
  return worst;
}

std::optional<Decision> overall_decision(const Validation& v) {
  if (v.vectors.empty()) return std::nullopt;
  Decision worst = Decision::pass;
  for (const auto& row : v.vectors) worst = std::max(worst, row.decision.value_or(Decision::fail));
  return worst;
}

std::string overall_kind(const Validation& v) {
  std::string kind;
  for (const auto& row : v.vectors) {
    if (row.kind.empty()) return "";
    if (kind.empty()) kind = row.kind;
    if (kind != row.kind) return "mixed";
  }
  return kind;
}

Vec3 rms_error_nT(const Validation& v) {
  Vec3 ss = Vec3::Zero();
  for (const auto& row : v.vectors) ss += row.error_nT.cwiseAbs2();
  return v.vectors.empty() ? ss : Vec3((ss / static_cast<double>(v.vectors.size())).cwiseSqrt());
}

}  // namespace hb::analysis
