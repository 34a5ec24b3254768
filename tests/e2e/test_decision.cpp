// One decision per run, told the same everywhere: the paper recipe with its limit tightened to
// 6 nT per axis, below the vectors' expanded uncertainty of about 8.6 nT, under each decision
// rule. The JSON, the Markdown, the HTML, the PDF's text, the terminal's table and the exit
// status must all carry the one decision the rule gives on the stored errors and U.
#include <cmath>

#include "e2e_support.hpp"

namespace hb::e2e {
namespace {

using nlohmann::json;

constexpr double kLimit_nT = 6.0;

// The rule as its definition reads, on one axis (written out here, apart from the code under
// test): 0 pass, 1 conditional pass, 2 conditional fail, 3 fail.
int axis_decision(const std::string& rule, double e, const json& U) {
  e = std::abs(e);
  if (rule == "simple") return e <= kLimit_nT ? 0 : 3;
  if (U.is_null()) return rule == "guarded" ? 3 : (e <= kLimit_nT ? 1 : 2);
  const double u = U.get<double>();
  if (e + u <= kLimit_nT) return 0;
  if (rule == "guarded") return 3;
  if (e <= kLimit_nT) return 1;
  return e - u <= kLimit_nT ? 2 : 3;
}

const char* const kJsonWord[] = {"pass", "conditional_pass", "conditional_fail", "fail"};
const char* const kHeadline[] = {"PASS", "CONDITIONAL PASS", "CONDITIONAL FAIL", "FAIL"};

class Decision : public BenchTest {
 protected:
  std::string tightened(const std::string& rule) {
    json recipe = json::parse(slurp(repo("recipes/hmr2300-paper.json")));
    for (auto& step : recipe["steps"])
      if (step.contains("validate")) {
        step["validate"]["limit_per_axis_nT"] = kLimit_nT;
        step["validate"]["decision_rule"] = rule;
      }
    const std::string name = "tight-" + rule + ".json";
    spit(dir_ / name, recipe.dump(2));
    return name;
  }
};

TEST_F(Decision, TheTightenedLimitRunHasOneDecisionInEveryFormatUnderEachRule) {
  int run = 0;
  for (const std::string rule : {"guarded", "simple", "non-binary"}) {
    SCOPED_TRACE(rule);
    const auto r = bench("run " + tightened(rule) + " --db bench.db --quiet");
    ++run;
    const json doc = json::parse(slurp(report_of("reports", run)));
    const json& v = doc.at("validation");
    EXPECT_EQ(v.at("decision_rule"), rule);
    // Every vector's decision is the rule's on its stored error and U, and the run's is the
    // worst of them.
    int worst = 0, open = 0;
    for (const auto& x : v.at("vectors")) {
      int d = 0;
      for (int i = 0; i < 3; ++i)
        d = std::max(d, axis_decision(rule, x.at("error_nT")[i].get<double>(),
                                      x.at("U_nT").is_null() ? json() : x.at("U_nT")[i]));
      EXPECT_EQ(x.at("decision"), kJsonWord[d]) << x.dump();
      worst = std::max(worst, d);
      open += d == 1 || d == 2;
      // U exceeds the limit on every axis, so no vector can be shown to conform.
      ASSERT_FALSE(x.at("U_nT").is_null());
      for (int i = 0; i < 3; ++i) EXPECT_GT(x.at("U_nT")[i].get<double>(), kLimit_nT);
    }
    EXPECT_EQ(v.at("decision"), kJsonWord[worst]);
    EXPECT_EQ(v.at("passed"), worst == 0);
    const std::string word = kHeadline[worst];
    if (rule == "guarded") {
      EXPECT_EQ(worst, 3) << "a guard band of U > limit leaves no pass";
    }
    if (rule == "non-binary") {
      EXPECT_EQ(open, static_cast<int>(v.at("vectors").size()));
    }
    // Binary rules never say conditional, anywhere.
    const std::string md = slurp(report_of("reports", run, ".md"));
    const std::string html = slurp(report_of("reports", run, ".html"));
    const std::string pdf_txt = (dir_ / ("run" + std::to_string(run) + ".txt")).string();
    ASSERT_EQ(std::system(("pdftotext " + quote(report_of("reports", run, ".pdf").string()) + " " +
                           quote(pdf_txt))
                              .c_str()),
              0);
    const std::string pdf = slurp(pdf_txt);
    if (rule != "non-binary") {
      for (const std::string* text : {&md, &html, &pdf, &r.out})
        EXPECT_EQ(text->find("CONDITIONAL"), std::string::npos) << *text;
    }
    EXPECT_NE(md.find("**Result: " + word + "**"), std::string::npos) << md;
    EXPECT_NE(html.find("\">" + word + "</div>"), std::string::npos) << "the HTML banner";
    EXPECT_NE(pdf.find(word), std::string::npos) << pdf;
    // The statement of conformity ends on the decision in every format.
    const std::string statement = doc.at("certificate").at("conformity");
    const std::string ending = ": " + word + ".";
    EXPECT_EQ(statement.substr(statement.size() - ending.size()), ending);
    EXPECT_NE(md.find(statement.substr(0, 40)), std::string::npos);
    // The exit status follows the decision: 0 on the conforming side, 1 on the other.
    EXPECT_EQ(r.exit_code, worst <= 1 ? 0 : 1) << r.err;
    EXPECT_NE(r.out.find("decision " + word + " under "), std::string::npos) << r.out;
  }
}

}  // namespace
}  // namespace hb::e2e
