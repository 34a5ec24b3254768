// A thermal calibration end to end on the in-process simulated bench with its chamber: the
// shipped recipe, a sensor with hidden temperature coefficients, and what the report says.
#include <cstdio>
#include "e2e_support.hpp"

#include "hb/calib/types.hpp"
#include "hb/sim/physics.hpp"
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
  // Validated at each plateau, each vector at its dwell's temperature.
  const auto& vectors = doc.at("validation").at("vectors");
  ASSERT_EQ(vectors.size(), 10u);
  for (std::size_t k = 0; k < vectors.size(); ++k)
    EXPECT_NEAR(vectors[k].at("temperature_C").get<double>(), -20.0 + 20.0 * (k / 2), 0.1) << k;
  EXPECT_NE(html.find("at -20.0 °C"), std::string::npos);
  EXPECT_EQ(html.find("-0.0 °C"), std::string::npos);
  Query q(dir_ / "bench.db");
  // Every dwell of every plateau: 6 zero-field sessions, 15 sweep dwells, 2 vectors.
  EXPECT_EQ(q.text("SELECT count(*) FROM step_temperatures"), std::to_string(5 * 23));
}

// The reading the simulated sensor gives for field B at its temperature T (docs/simulation.md),
// without noise or session offset.
calib::Vec3 reading_at(const calib::Vec3& B, double T_C, const double* offset,
                       const double* scale) {
  const sim::SensorTruth t;  // the default sensor, as the configuration leaves it
  const double dT = T_C - 20.0;
  calib::Vec3 W;
  for (std::size_t i = 0; i < 3; ++i) {
    double w = t.B0_nT[i] + offset[i] * dT, AB = 0.0;
    for (std::size_t j = 0; j < 3; ++j) {
      if (std::abs(B[static_cast<int>(j)]) > t.b_threshold_nT) w += t.b_ij_nT[i][j];
      AB += t.A[i][j] * B[static_cast<int>(j)];
    }
    W[static_cast<int>(i)] = w + (1.0 + scale[i] * 1e-6 * dT) * AB;
  }
  return W;
}

TEST_F(ThermalRunTest, CorrectAppliesTheModelAtEachRowsTemperatureAndFlagsOutsideTheRange) {
  write_config();
  ASSERT_EQ(bench("--config bench.json run " + repo("recipes/hmr2300-thermal.json") +
                  " --db bench.db --quiet")
                .exit_code,
            0);
  const calib::Vec3 B(30000.0, 20000.0, 15000.0);  // within the sweeps' positive levels
  std::string csv = "x_nT,y_nT,z_nT,sensor_C\n";
  for (const double T : {-20.0, 5.0, 60.0, 70.0}) {
    const auto W = reading_at(B, T, kOffset, kScale);
    char row[160];
    std::snprintf(row, sizeof row, "%.3f,%.3f,%.3f,%g\n", W[0], W[1], W[2], T);
    csv += row;
  }
  spit(dir_ / "readings.csv", csv);
  const auto r = bench(
      "correct --serial SIM-0001 --db bench.db --in readings.csv "
      "--temperature-column sensor_C");
  ASSERT_EQ(r.exit_code, 0) << r.err;
  const auto rows = lines_of(r.out);
  ASSERT_EQ(rows.size(), 5u) << r.out;
  EXPECT_EQ(rows[0], "x_nT,y_nT,z_nT,sensor_C,x_corr_nT,y_corr_nT,z_corr_nT,in_calibrated_range");
  for (std::size_t k = 1; k < rows.size(); ++k) {
    double x, y, z, T, cx, cy, cz;
    int in_range;
    ASSERT_EQ(std::sscanf(rows[k].c_str(), "%lf,%lf,%lf,%lf,%lf,%lf,%lf,%d", &x, &y, &z, &T, &cx,
                          &cy, &cz, &in_range),
              8)
        << rows[k];
    // Within the calibration's own U at its fields (B0 and A's, a few nT), where ignoring the
    // temperature would be off by ~300 ppm/°C × 40 °C × 30 µT = 360 nT.
    if (T <= 60.0) {
      EXPECT_NEAR(cx, B[0], 15.0) << rows[k];
      EXPECT_NEAR(cy, B[1], 15.0) << rows[k];
      EXPECT_NEAR(cz, B[2], 15.0) << rows[k];
    }
    EXPECT_EQ(in_range, T <= 60.0 ? 1 : 0) << rows[k];
  }
  // Without the column, the same readings are taken at the reference plateau's temperature.
  const auto plain = bench("correct --serial SIM-0001 --db bench.db --in readings.csv");
  double cx = 0;
  ASSERT_EQ(std::sscanf(lines_of(plain.out)[1].c_str(), "%*f,%*f,%*f,%*f,%lf", &cx), 1);
  EXPECT_GT(std::abs(cx - B[0]), 100.0);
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
