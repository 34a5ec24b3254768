// A thermal calibration end to end on the in-process simulated bench with its chamber: the
// shipped recipe, a sensor with hidden temperature coefficients, and what the report says.
#include "e2e_support.hpp"
#include "test_resume_support.hpp"

namespace hb::e2e {
namespace {

using nlohmann::json;

class ThermalRunTest : public BenchTest {
 protected:
  static constexpr double kOffset[3] = {1.8, -2.4, 0.9};       // nT/°C, hidden
  static constexpr double kScale[3] = {250.0, -180.0, 320.0};  // ppm/°C, hidden
  void write_config(const std::string& chamber = "sim") {
    spit(dir_ / "bench.json",
         R"({"chamber": ")" + chamber + R"(", "sim": {"seed": 5, "sensor": {"tempco": {
           "offset_nT_per_C": [1.8, -2.4, 0.9], "scale_ppm_per_C": [250, -180, 320],
           "T_ref_C": 20}}}})");
  }
};

TEST_F(ThermalRunTest, TheReportStatesTheCoefficientsWithTheirUncertaintiesAndRange) {
  write_config();
  const auto r = bench("--config bench.json run " + repo("recipes/hmr2300-thermal.json") +
                       " --db bench.db --quiet");
  ASSERT_EQ(r.exit_code, 0) << r.err << r.out;
  const auto doc = json::parse(slurp(report_of("reports", 1)));
  const auto& t = doc.at("parameters").at("tempco");
  const auto& U = doc.at("expanded_uncertainties").at("tempco");
  EXPECT_EQ(t.at("T_ref_C").get<double>(), 20.0);
  EXPECT_EQ(U.at("T_ref_C").get<double>(), 0.0);
  for (int i = 0; i < 3; ++i) {
    const double o = t.at("offset_nT_per_C")[i], uo = U.at("offset_nT_per_C")[i];
    const double s = t.at("scale_ppm_per_C")[i], us = U.at("scale_ppm_per_C")[i];
    EXPECT_GT(uo, 0.0);
    EXPECT_LE(uo, 0.1) << "axis " << i;
    EXPECT_LE(us, 2.0) << "axis " << i;
    // Found: within 3 U (the Monte-Carlo checks the coverage itself).
    EXPECT_NEAR(o, kOffset[i], 3.0 * uo) << "axis " << i;
    EXPECT_NEAR(s, kScale[i], 3.0 * us) << "axis " << i;
  }
  const auto& range = doc.at("validity").at("temperature_C");
  EXPECT_NEAR(range[0].get<double>(), -20.0, 0.1);
  EXPECT_NEAR(range[1].get<double>(), 60.0, 0.1);
  // Every plateau's validation vectors, corrected at their own temperature, pass.
  EXPECT_NE(r.out.find("RESULT: PASS"), std::string::npos) << r.out;
  const std::string html = slurp(report_of("reports", 1, ".html"));
  EXPECT_NE(html.find("Temperature coefficients"), std::string::npos);
  EXPECT_NE(html.find("for the sensor at -20.0 to 60.0 °C"), std::string::npos);
  Query q(dir_ / "bench.db");
  // Every dwell of every plateau: 6 zero-field sessions, 15 sweep dwells, 2 vectors.
  EXPECT_EQ(q.text("SELECT count(*) FROM step_temperatures"), std::to_string(5 * 23));
}

TEST_F(ThermalRunTest, WithoutAChamberTheRunIsRefusedBeforeAnythingMoves) {
  write_config("none");
  const auto r = bench("--config bench.json run " + repo("recipes/hmr2300-thermal.json") +
                       " --db bench.db --quiet");
  EXPECT_EQ(r.exit_code, 3) << r.err << r.out;
  EXPECT_NE((r.err + r.out).find("no chamber is configured"), std::string::npos) << r.err << r.out;
}

}  // namespace
}  // namespace hb::e2e
