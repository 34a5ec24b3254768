// `bench correct` with the paper's own calibration on the paper's printed "measured" column
// (docs/calibration.md "Golden checks", docs/calibration.md, the printed Table 1).
#include <Eigen/LU>
#include <nlohmann/json.hpp>

#include "e2e_support.hpp"
#include "hb/calib/paper_data.hpp"

namespace hb::e2e {
namespace {

using nlohmann::json;

class Correct : public BenchTest {
 protected:
  void SetUp() override {
    BenchTest::SetUp();
    // The paper's calibration as a person would type it: eq. 11, b as row sums only.
    const auto B0 = calib::paper_B0_nT();
    const auto b = calib::paper_b_nT();
    const auto A = calib::paper_A();
    json doc = {{"model", "paper"},
                {"parameters",
                 {{"B0_nT", {B0[0], B0[1], B0[2]}},
                  {"b_nT", {b[0], b[1], b[2]}},
                  {"A",
                   {{A(0, 0), A(0, 1), A(0, 2)},
                    {A(1, 0), A(1, 1), A(1, 2)},
                    {A(2, 0), A(2, 1), A(2, 2)}}}}}};
    spit(dir_ / "paper-calibration.json", doc.dump(2));
    std::string csv = "row,x_nT,y_nT,z_nT\n";
    int k = 1;
    for (const auto& row : calib::paper_table1())
      csv += std::to_string(k++) + "," + std::to_string(row.measured_nT[0]) + "," +
             std::to_string(row.measured_nT[1]) + "," + std::to_string(row.measured_nT[2]) + "\n";
    spit(dir_ / "measured.csv", csv);
  }

  // Corrected vectors from the output CSV, checking the passed-through row column.
  std::vector<calib::Vec3> corrected(const std::string& out) {
    std::istringstream in(out);
    std::string line;
    std::getline(in, line);
    EXPECT_EQ(line, "row,x_nT,y_nT,z_nT,x_corr_nT,y_corr_nT,z_corr_nT");
    std::vector<calib::Vec3> v;
    while (std::getline(in, line)) {
      std::vector<std::string> f;
      std::stringstream ss(line);
      for (std::string x; std::getline(ss, x, ',');) f.push_back(x);
      EXPECT_EQ(f.size(), 7u) << line;
      EXPECT_EQ(f[0], std::to_string(v.size() + 1));
      v.emplace_back(std::stod(f[4]), std::stod(f[5]), std::stod(f[6]));
    }
    return v;
  }
};

TEST_F(Correct, PaperNoBReproducesThePrintedTable1) {
  const auto r =
      bench("correct --calibration paper-calibration.json --model paper-no-b --in measured.csv");
  ASSERT_EQ(r.exit_code, 0) << r.err;
  const auto got = corrected(r.out);
  ASSERT_EQ(got.size(), calib::kPaperTable1Rows);
  // Printed to 0.1 nT (±0.05 each in W and in the printed result) with A to 4 decimals:
  // docs/calibration.md allows 0.3 nT, which row 3's z (0.28 nT) needs.
  for (std::size_t i = 0; i < got.size(); ++i)
    for (int k = 0; k < 3; ++k)
      EXPECT_NEAR(got[i][k], calib::paper_table1()[i].corrected_nT[k], 0.3) << "row " << i + 1;
}

TEST_F(Correct, FullModelShiftsEveryRowByMinusAInverseB) {
  const auto r = bench(
      "correct --calibration paper-calibration.json --model paper --in measured.csv --out "
      "corrected.csv");
  ASSERT_EQ(r.exit_code, 0) << r.err;
  const auto got = corrected(slurp(dir_ / "corrected.csv"));
  ASSERT_EQ(got.size(), calib::kPaperTable1Rows);
  const calib::Vec3 shift =
      -calib::paper_A().lu().solve(calib::paper_b_nT());  // ≈ (11.9, 40.6, 9.1)
  EXPECT_NEAR(shift[1], 40.6, 0.05);
  for (std::size_t i = 0; i < got.size(); ++i)
    for (int k = 0; k < 3; ++k)
      EXPECT_NEAR(got[i][k], calib::paper_table1()[i].corrected_nT[k] + shift[k], 0.3)
          << "row " << i + 1;
}

TEST_F(Correct, StdinToStdoutAndBadInputNamesTheLine) {
  const auto ok =
      bench("correct --calibration paper-calibration.json", "x_nT,y_nT,z_nT\n278.7,2234.7,564.9\n");
  ASSERT_EQ(ok.exit_code, 0) << ok.err;
  EXPECT_NE(ok.out.find("x_corr_nT"), std::string::npos);
  const auto bad = bench("correct --calibration paper-calibration.json --out never.csv",
                         "x_nT,y_nT,z_nT\n1,2,3\n1,abc,3\n");
  EXPECT_EQ(bad.exit_code, 2);
  EXPECT_NE(bad.err.find("line 3"), std::string::npos) << bad.err;
  EXPECT_NE(bad.err.find("y_nT"), std::string::npos) << bad.err;
  EXPECT_FALSE(std::filesystem::exists(dir_ / "never.csv"));
  const auto nocol = bench("correct --calibration paper-calibration.json", "a,b,c\n1,2,3\n");
  EXPECT_EQ(nocol.exit_code, 2);
  EXPECT_NE(nocol.err.find("x_nT"), std::string::npos);
  spit(
      dir_ / "broken.json",
      R"({"model": "paper", "parameters": {"B0_nT": [1, 2], "b_nT": [0,0,0], "A": [[1,0,0],[0,1,0],[0,0,1]]}})");
  const auto badcal = bench("correct --calibration broken.json", "x_nT,y_nT,z_nT\n1,2,3\n");
  EXPECT_EQ(badcal.exit_code, 2);
  EXPECT_NE(badcal.err.find("broken.json: parameters.B0_nT"), std::string::npos) << badcal.err;
}

TEST_F(Correct, StoredCalibrationOfASerialIsTheLatestCompletedRunsDocument) {
  // A calibration, not a check: only a calibration stands as the serial's.
  std::string text = slurp(repo("recipes/quick.json"));
  text.replace(text.find("\"purpose\": \"check\""), 18, "\"purpose\": \"calibration\"");
  spit(dir_ / "quick-calibration.json", text);
  const std::string recipe = "quick-calibration.json";
  ASSERT_EQ(bench("run " + recipe + " --db bench.db --quiet --seed 1").exit_code, 0);
  ASSERT_EQ(bench("run " + recipe + " --db bench.db --quiet --seed 2").exit_code, 0);
  const auto by_serial = bench("correct --serial SIM-0001 --db bench.db --in measured.csv");
  ASSERT_EQ(by_serial.exit_code, 0) << by_serial.err;
  const auto by_file = bench("correct --calibration " + quote(report_of("reports", 2).string()) +
                             " --in measured.csv");
  ASSERT_EQ(by_file.exit_code, 0) << by_file.err;
  EXPECT_EQ(by_serial.out, by_file.out);
  const auto older = bench("correct --calibration " + quote(report_of("reports", 1).string()) +
                           " --in measured.csv");
  EXPECT_NE(by_serial.out, older.out);
}

}  // namespace
}  // namespace hb::e2e
