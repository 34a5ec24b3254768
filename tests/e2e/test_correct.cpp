// `bench correct` with the paper's own calibration on the paper's printed "measured" column
// (docs/calibration.md "Golden checks", docs/calibration.md, the printed Table 1).
#include <fmt/format.h>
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

TEST_F(Correct, TheCalibratedRangeIsStatedAndEachRowSaysWhetherItIsInIt) {
  // quick.json sweeps each axis at +2000 and +5000 nT: that span per axis, and nothing else.
  std::string text = slurp(repo("recipes/quick.json"));
  text.replace(text.find("\"purpose\": \"check\""), 18, "\"purpose\": \"calibration\"");
  spit(dir_ / "quick-calibration.json", text);
  ASSERT_EQ(bench("run quick-calibration.json --db bench.db --quiet").exit_code, 0);
  const auto doc_path = report_of("reports", 1).string();
  const json doc = json::parse(slurp(doc_path));
  const json expected = {
      {"x", {{2000.0, 5000.0}}}, {"y", {{2000.0, 5000.0}}}, {"z", {{2000.0, 5000.0}}}};
  EXPECT_EQ(doc.at("validity").at("ranges_nT"), expected) << doc.at("validity").dump();
  EXPECT_NE(slurp(report_of("reports", 1, ".md")).find("Calibrated range"), std::string::npos);
  // A reading of a field inside on every axis, one at zero field (the sensor's offset) and one
  // with z negative, each made from the document's own parameters: 1, 0, 0.
  Eigen::Matrix3d A;
  Eigen::Vector3d B0, b;
  for (int i = 0; i < 3; ++i) {
    B0(i) = doc.at("parameters").at("B0_nT")[i];
    b(i) = doc.at("parameters").at("b_nT")[i];
    for (int j = 0; j < 3; ++j) A(i, j) = doc.at("parameters").at("A")[i][j];
  }
  auto reading = [&](const Eigen::Vector3d& B, bool with_b) {
    const Eigen::Vector3d W = B0 + (with_b ? b : Eigen::Vector3d::Zero()) + A * B;
    return fmt::format("{:.3f},{:.3f},{:.3f}\n", W(0), W(1), W(2));
  };
  const std::string csv = "x_nT,y_nT,z_nT\n" + reading({3000, 2500, 4000}, true) +
                          reading({0, 0, 0}, false) + reading({3000, 2500, -4000}, true);
  const auto r = bench("correct --calibration " + quote(doc_path), csv);
  ASSERT_EQ(r.exit_code, 0) << r.err;
  const auto rows = lines_of(r.out);
  ASSERT_EQ(rows.size(), 4u) << r.out;
  EXPECT_EQ(rows[0], "x_nT,y_nT,z_nT,x_corr_nT,y_corr_nT,z_corr_nT,in_calibrated_range");
  EXPECT_EQ(rows[1].substr(rows[1].rfind(',') + 1), "1") << rows[1];
  EXPECT_EQ(rows[2].substr(rows[2].rfind(',') + 1), "0") << rows[2];
  EXPECT_EQ(rows[3].substr(rows[3].rfind(',') + 1), "0") << rows[3];
  // A document without a validity (written by hand) gets no such column.
  const auto hand =
      bench("correct --calibration paper-calibration.json", "x_nT,y_nT,z_nT\n1,2,3\n");
  EXPECT_EQ(lines_of(hand.out).at(0), "x_nT,y_nT,z_nT,x_corr_nT,y_corr_nT,z_corr_nT");
}

// What `bench correct` refuses of a reading, and the words: `stderr` of a run on `csv`.
class CorrectHostile : public Correct {
 protected:
  std::string refusal(const std::string& csv) {
    const auto r = bench("correct --calibration paper-calibration.json --out out.csv", csv);
    EXPECT_EQ(r.exit_code, 2) << r.out;
    EXPECT_FALSE(std::filesystem::exists(dir_ / "out.csv"));
    EXPECT_FALSE(std::filesystem::exists(dir_ / "out.csv.partial"));
    return r.err;
  }
};

TEST_F(CorrectHostile, AReadingIsADecimalNumberWithinTheSensorsRange) {
  // strtod read "0x10" as 16 nT and took 1e308, inf and nan.
  EXPECT_EQ(refusal("x_nT,y_nT,z_nT\n0x10,1,2\n"),
            "bench: stdin: line 2: x_nT: '0x10' is not a decimal number\n");
  EXPECT_EQ(refusal("x_nT,y_nT,z_nT\n1,inf,2\n"),
            "bench: stdin: line 2: y_nT: 'inf' is not a decimal number\n");
  EXPECT_EQ(refusal("x_nT,y_nT,z_nT\n1,2,nan\n"),
            "bench: stdin: line 2: z_nT: 'nan' is not a decimal number\n");
  // The HMR2300's full scale is ±2 G: 30 000 counts of 1/15 000 G (the sensor catalog).
  EXPECT_EQ(refusal("x_nT,y_nT,z_nT\n1e308,1,2\n"),
            "bench: stdin: line 2: x_nT: '1e308' is beyond the sensor's range (±200000 nT)\n");
  EXPECT_EQ(refusal("x_nT,y_nT,z_nT\n1,-200001,2\n"),
            "bench: stdin: line 2: y_nT: '-200001' is beyond the sensor's range (±200000 nT)\n");
  EXPECT_EQ(refusal("x_nT,y_nT,z_nT\n1,2,1e400\n"),
            "bench: stdin: line 2: z_nT: '1e400' is beyond the sensor's range (±200000 nT)\n");
  const auto edge = bench("correct --calibration paper-calibration.json",
                          "x_nT,y_nT,z_nT\n-200000,+2e5,1.5E+2\n");
  EXPECT_EQ(edge.exit_code, 0) << edge.err;
}

TEST_F(CorrectHostile, AnyByteInTheInputIsShownEscapedAndTheMessageIsWhole) {
  // The message used to end at the NUL; an escape sequence went to the terminal as it was.
  EXPECT_EQ(refusal(std::string("x_nT,y_nT,z_nT\n1,2\0abc,3\n", 26)),
            "bench: stdin: line 2: y_nT: '2\\x00abc' is not a decimal number\n");
  EXPECT_EQ(refusal("x_nT,y_nT,z_nT\n1,\x1b[2J\xff,3\n"),
            "bench: stdin: line 2: y_nT: '\\x1B[2J\\xFF' is not a decimal number\n");
  EXPECT_EQ(refusal("x_nT,y_nT,z_nT\n1,2,\"3\n4\n"),
            "bench: stdin: line 2, byte 5: not CSV: a quote not closed\n");
  EXPECT_EQ(refusal("x_nT,y_nT,z_nT\n1,2,\"3\"x\n"),
            "bench: stdin: line 2, byte 8: not CSV: text after a closing quote\n");
}

TEST_F(CorrectHostile, UnicodeOtherThanUtf8IsRefusedInWords) {
  // Its byte-order mark went through as raw bytes, then "no column 'x_nT'".
  EXPECT_EQ(refusal("\xff\xfex\0_\0n\0T\0"), "bench: stdin: file is UTF-16; save it as UTF-8\n");
  EXPECT_EQ(refusal("\xfe\xff\0x\0_"), "bench: stdin: file is UTF-16; save it as UTF-8\n");
  EXPECT_EQ(refusal(std::string("\xff\xfe\0\0x\0\0\0", 8)),
            "bench: stdin: file is UTF-32; save it as UTF-8\n");
  EXPECT_EQ(refusal(std::string("x\0_\0n\0T\0", 8)),
            "bench: stdin: line 1: a NUL byte: not text (UTF-16 without a byte-order mark?); "
            "save it as UTF-8\n");
}

TEST_F(CorrectHostile, AnOutputThatCannotBeWrittenIsRefusedByName) {
  std::filesystem::create_directories(dir_ / "adir");
  const auto r =
      bench("correct --calibration paper-calibration.json --out adir", "x_nT,y_nT,z_nT\n1,2,3\n");
  EXPECT_EQ(r.exit_code, 2);
  EXPECT_EQ(r.err, "bench: adir: cannot write the file (Is a directory)\n");
  EXPECT_FALSE(std::filesystem::exists(dir_ / "adir.partial"));
}

TEST_F(CorrectHostile, PassedThroughColumnsAreByteForByteWhatWasRead) {
  // Spaces, quotes, a quoted line break, a lone CR and bytes that are not UTF-8: the input's
  // own fields are not rewritten, only the corrected ones are added.
  const std::string header = "id , note ,x_nT,y_nT,z_nT";
  const std::string row1 = "  7 ,\"a \"\"b\"\",\r\nc\", 278.7 ,2234.7,564.9";
  const std::string row2 = "\xff\r x,\"\",278.7,2234.7,564.9";
  // The added fields of these readings, as a plain file gets them.
  const auto plain =
      bench("correct --calibration paper-calibration.json", "x_nT,y_nT,z_nT\n278.7,2234.7,564.9\n");
  ASSERT_EQ(plain.exit_code, 0) << plain.err;
  const std::string added = plain.out.substr(plain.out.find("564.9,") + 5);
  const auto r = bench("correct --calibration paper-calibration.json",
                       header + "\r\n" + row1 + "\r\n" + row2 + "\r\n");
  ASSERT_EQ(r.exit_code, 0) << r.err;
  auto crlf = [](std::string s) { return s.substr(0, s.size() - 1) + "\r\n"; };
  EXPECT_EQ(r.out, header + ",x_corr_nT,y_corr_nT,z_corr_nT\r\n" + row1 + crlf(added) + row2 +
                       crlf(added));
}

}  // namespace
}  // namespace hb::e2e
