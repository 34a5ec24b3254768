// What a document decides: the decision of a validation vector under the stated rule, and
// the figures every format shows of a fit.
#include "hb/analysis/document.hpp"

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

const char* const kDecisionRule =
    "ILAC-G8 guarded acceptance, guard band U (95 %): pass when every |e_i| + U_i <= limit, fail "
    "when some |e_i| - U_i > limit, conditional otherwise";

const char* to_string(Decision d) {
  switch (d) {
    case Decision::pass:
      return "pass";
    case Decision::fail:
      return "fail";
    case Decision::conditional:
      return "conditional";
  }
  return "unknown";
}

std::optional<Decision> decision_from_string(std::string_view s) {
  for (const auto d : {Decision::pass, Decision::fail, Decision::conditional})
    if (s == to_string(d)) return d;
  return std::nullopt;
}

Decision decide(const Vec3& error_nT, const std::optional<Vec3>& U_nT, double limit_per_axis_nT) {
  const Vec3 e = error_nT.cwiseAbs();
  const Vec3 U = U_nT ? *U_nT : Vec3::Zero();
  if (((e - U).array() > limit_per_axis_nT).any()) return Decision::fail;
  if (U_nT && ((e + U).array() <= limit_per_axis_nT).all()) return Decision::pass;
  return Decision::conditional;
}

std::optional<Decision> overall_decision(const Validation& v) {
  if (v.vectors.empty()) return std::nullopt;
  Decision out = Decision::pass;
  for (const auto& row : v.vectors) {
    if (row.decision == Decision::fail) return Decision::fail;
    if (row.decision != Decision::pass) out = Decision::conditional;
  }
  return out;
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
