// The decision rules on errors and uncertainties placed on either side of a limit: each rule
// gives the outcome its definition names, the worst axis decides a vector, and the binary
// rules never say "conditional".
#include <gtest/gtest.h>

#include "hb/analysis/document.hpp"

namespace hb::analysis {
namespace {

using calib::DecisionRule;

// One axis carries the error, the others are exact; U is the same on every axis.
Decision on_x(DecisionRule rule, double e, std::optional<double> U, double limit = 6.0) {
  const std::optional<Vec3> u = U ? std::optional<Vec3>(Vec3::Constant(*U)) : std::nullopt;
  return decide(rule, Vec3(e, 0.0, 0.0), u, limit);
}

TEST(Decision, GuardedAcceptancePassesOnlyWithTheGuardBandInside) {
  EXPECT_EQ(on_x(DecisionRule::guarded, 2.0, 3.0), Decision::pass);   // 2 + 3 <= 6
  EXPECT_EQ(on_x(DecisionRule::guarded, 3.0, 3.0), Decision::pass);   // on the boundary
  EXPECT_EQ(on_x(DecisionRule::guarded, 4.0, 3.0), Decision::fail);   // within, U reaches over
  EXPECT_EQ(on_x(DecisionRule::guarded, 7.0, 3.0), Decision::fail);   // over, within U
  EXPECT_EQ(on_x(DecisionRule::guarded, -4.0, 3.0), Decision::fail);  // the sign plays no part
  // Without U conformity cannot be shown.
  EXPECT_EQ(on_x(DecisionRule::guarded, 0.0, std::nullopt), Decision::fail);
}

TEST(Decision, SimpleAcceptanceComparesTheErrorAlone) {
  EXPECT_EQ(on_x(DecisionRule::simple, 4.0, 3.0), Decision::pass);
  EXPECT_EQ(on_x(DecisionRule::simple, 6.0, 30.0), Decision::pass);
  EXPECT_EQ(on_x(DecisionRule::simple, 6.5, 0.0), Decision::fail);
  EXPECT_EQ(on_x(DecisionRule::simple, 4.0, std::nullopt), Decision::pass);
}

TEST(Decision, TheNonBinaryRuleKeepsConditionalPassAndConditionalFailApart) {
  EXPECT_EQ(on_x(DecisionRule::non_binary, 2.0, 3.0), Decision::pass);
  EXPECT_EQ(on_x(DecisionRule::non_binary, 4.0, 3.0), Decision::conditional_pass);
  EXPECT_EQ(on_x(DecisionRule::non_binary, 6.0, 3.0), Decision::conditional_pass);
  EXPECT_EQ(on_x(DecisionRule::non_binary, 8.0, 3.0), Decision::conditional_fail);
  EXPECT_EQ(on_x(DecisionRule::non_binary, 9.0, 3.0), Decision::conditional_fail);
  EXPECT_EQ(on_x(DecisionRule::non_binary, 9.5, 3.0), Decision::fail);
  // Without U the side of the limit is all that is known.
  EXPECT_EQ(on_x(DecisionRule::non_binary, 1.0, std::nullopt), Decision::conditional_pass);
  EXPECT_EQ(on_x(DecisionRule::non_binary, 60.0, std::nullopt), Decision::conditional_fail);
}

TEST(Decision, TheWorstAxisDecidesAVectorAndTheWorstVectorAValidation) {
  const Vec3 U = Vec3::Constant(3.0);
  EXPECT_EQ(decide(DecisionRule::non_binary, Vec3(1.0, 5.0, 8.0), U, 6.0),
            Decision::conditional_fail);
  EXPECT_EQ(decide(DecisionRule::non_binary, Vec3(1.0, 5.0, -20.0), U, 6.0), Decision::fail);
  Validation v;
  EXPECT_FALSE(overall_decision(v));
  for (const auto d : {Decision::pass, Decision::conditional_pass, Decision::pass}) {
    ValidationRow row;
    row.decision = d;
    v.vectors.push_back(row);
  }
  EXPECT_EQ(overall_decision(v), Decision::conditional_pass);
}

TEST(Decision, EachDecisionHasOneWordForJsonAndOneForAPerson) {
  for (const auto d :
       {Decision::pass, Decision::conditional_pass, Decision::conditional_fail, Decision::fail})
    EXPECT_EQ(decision_from_string(to_string(d)), d);
  EXPECT_STREQ(to_string(Decision::conditional_fail), "conditional_fail");
  EXPECT_STREQ(headline(Decision::conditional_fail), "CONDITIONAL FAIL");
  EXPECT_TRUE(conforms(Decision::conditional_pass));
  EXPECT_FALSE(conforms(Decision::conditional_fail));
  for (const auto rule : calib::all_decision_rules())
    EXPECT_EQ(calib::decision_rule_from_string(calib::to_string(rule)), rule);
}

}  // namespace
}  // namespace hb::analysis
