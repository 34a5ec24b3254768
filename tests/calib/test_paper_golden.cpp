// Golden checks from the paper's own numbers (docs/calibration.md "Golden checks").
#include <cmath>
#include <utility>
#include <vector>

#include <gtest/gtest.h>
#include <Eigen/LU>

#include "hb/calib/paper_data.hpp"
#include "hb/calib/validation.hpp"

namespace hb::calib {
namespace {

// Printed digits: W and the corrected column to 0.1 nT (±0.05 each); through A⁻¹ (row
// sums of |A⁻¹| ≤ 1.098) W's rounding is ≤ 0.055, so rounding alone explains ≤ 0.105 nT.
// A printed to 4 decimals adds up to 5e-5·Σ_j|B_j|, which for Table-1 fields could reach
// 0.6 nT but in fact reaches 0.28 nT once (row 3, z): hence ≤ 0.1 nT for all values but
// one and ≤ 0.3 nT for every value.
constexpr double kRoundingTol_nT = 0.105;
constexpr double kWorstTol_nT = 0.3;
// Modulus printed to 0.1 nT (±0.05) of an error vector whose components carry the
// rounding above: the spec's 0.15 nT.
constexpr double kModulusTol_nT = 0.15;
// A figure quoted to 0.1 nT in the summary is within ±0.05 of the exact one.
constexpr double kQuotedTol_nT = 0.05;
// The summary's "≈ (+11.9, +40.6, +9.1)": −A⁻¹b is in fact (11.87, 40.63, 9.04), so its
// z is quoted 0.06 high; "≈" is read as within one unit of the last digit.
constexpr double kAboutTol_nT = 0.1;

std::vector<std::pair<Vec3, Vec3>> table1_pairs() {
  std::vector<std::pair<Vec3, Vec3>> v;
  for (const PaperTable1Row& r : paper_table1()) v.emplace_back(r.true_nT, r.measured_nT);
  return v;
}

// Per axis, how far `corrected(row) − shift` is from the printed corrected value.
void expect_matches_printed(const Calibration& cal, const Vec3& shift_nT) {
  int above_rounding = 0;
  for (std::size_t k = 0; k < kPaperTable1Rows; ++k) {
    const PaperTable1Row& r = paper_table1()[k];
    const Vec3 diff = cal.correct(r.measured_nT) - shift_nT - r.corrected_nT;
    for (int i = 0; i < 3; ++i) {
      EXPECT_LE(std::abs(diff(i)), kWorstTol_nT) << "row " << k + 1 << " axis " << i;
      if (std::abs(diff(i)) > kRoundingTol_nT) ++above_rounding;
    }
  }
  EXPECT_LE(above_rounding, 1);
}

TEST(PaperGolden, NoBModelReproducesPrintedCorrectedColumnAndModulus) {
  const Calibration cal = paper_calibration(Model::paper_no_b);
  expect_matches_printed(cal, Vec3::Zero());
  // Row 3, z: the one value beyond rounding, 0.28 nT per the summary.
  const PaperTable1Row& row3 = paper_table1()[2];
  EXPECT_NEAR(std::abs(cal.correct(row3.measured_nT).z() - row3.corrected_nT.z()), 0.28,
              kQuotedTol_nT);
  for (const PaperTable1Row& r : paper_table1()) {
    EXPECT_NEAR((cal.correct(r.measured_nT) - r.true_nT).norm(), r.modulus_nT, kModulusTol_nT);
  }
}

TEST(PaperGolden, FullModelDiffersFromPrintedByMinusAInverseB) {
  const Vec3 shift = -paper_A().partialPivLu().solve(paper_b_nT());
  EXPECT_NEAR(shift.x(), 11.9, kAboutTol_nT);
  EXPECT_NEAR(shift.y(), 40.6, kAboutTol_nT);
  EXPECT_NEAR(shift.z(), 9.1, kAboutTol_nT);
  expect_matches_printed(paper_calibration(Model::paper), shift);
}

TEST(PaperGolden, FullModelValidatesWithinFiftyNanotesla) {
  const ValidationResult v =
      validate(paper_calibration(Model::paper), table1_pairs(), kPaperLimitPerAxis_nT);
  ASSERT_EQ(v.vectors.size(), kPaperTable1Rows);
  EXPECT_TRUE(v.passed);
  // Summary: mean modulus 34.5 nT, largest single-axis error 48.5 nT (both to 0.1 nT).
  EXPECT_NEAR(v.mean_modulus_nT, 34.5, kQuotedTol_nT);
  EXPECT_NEAR(v.max_axis_error_nT, 48.5, kQuotedTol_nT);
}

TEST(PaperGolden, PrintedColumnStatisticsFromNoBModel) {
  const ValidationResult v =
      validate(paper_calibration(Model::paper_no_b), table1_pairs(), kPaperLimitPerAxis_nT);
  EXPECT_TRUE(v.passed);
  // Summary: printed moduli average 41.4 nT; printed largest axis error 49.1 nT (row 14,
  // y). Recomputed values carry the per-value tolerances above on top of the quoted digit.
  EXPECT_NEAR(v.mean_modulus_nT, 41.4, kQuotedTol_nT + kModulusTol_nT);
  EXPECT_NEAR(v.max_axis_error_nT, 49.1, kQuotedTol_nT + kRoundingTol_nT);
  double printed_mean = 0.0;
  for (const PaperTable1Row& r : paper_table1()) printed_mean += r.modulus_nT;
  EXPECT_NEAR(printed_mean / kPaperTable1Rows, 41.4, kQuotedTol_nT);
}

TEST(PaperGolden, ForwardThenCorrectReturnsTheInput) {
  for (Model m : {Model::paper, Model::paper_no_b, Model::affine}) {
    const Calibration cal = paper_calibration(m);
    for (const PaperTable1Row& r : paper_table1()) {
      EXPECT_LE((cal.correct(cal.forward(r.true_nT)) - r.true_nT).cwiseAbs().maxCoeff(), 1e-6)
          << to_string(m);
    }
  }
  // Eq. 11 read as an affine map is the paper model for fields on all three axes.
  const Vec3 B(1000, 2000, 3000);
  EXPECT_LE(
      (paper_calibration(Model::affine).forward(B) - paper_calibration(Model::paper).forward(B))
          .norm(),
      1e-9);
}

}  // namespace
}  // namespace hb::calib
