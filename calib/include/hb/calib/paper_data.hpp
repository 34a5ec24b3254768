#pragma once
// The numbers printed in Hao, Sheng & Chen (2011): eq. 11 and Table 1. Golden data for the
// unit tests, the end-to-end tests and `bench correct`.
#include <array>
#include <cstddef>
#include <vector>

#include "hb/calib/calibration.hpp"

namespace hb::calib {

// Eq. 11 (B0 to the printed 6 digits; §1.1 rounds it to −622.69, 1320.20, −444.48).
Vec3 paper_B0_nT();
Vec3 paper_b_nT();  // row sums b_i; the paper does not print b_ij
Mat3 paper_A();     // printed to 4 decimals

// Paper §1.4: 500, 1000, …, 5000 nT on each axis.
std::vector<double> paper_sweep_levels_nT();
inline constexpr std::size_t kPaperZeroFieldSessions = 10;
inline constexpr std::size_t kPaperSamplesPerSession = 1200;  // 10 Hz × 2 min (§1.1)
inline constexpr double kPaperLimitPerAxis_nT = 50.0;         // §2 "within 50 nT"

// Eq. 11 as the given model: paper and paper-no-b hold B0, b and A as printed; affine holds
// o = B0 + b and M = A, which is eq. 11 read literally for a field on all three axes.
Calibration paper_calibration(Model model);

struct PaperTable1Row {
  Vec3 true_nT;
  Vec3 corrected_nT;  // printed to 0.1 nT
  double modulus_nT;  // printed to 0.1 nT
  Vec3 measured_nT;   // printed to 0.1 nT; the first x, printed "2 78.7", is 278.7
};
inline constexpr std::size_t kPaperTable1Rows = 14;
const std::array<PaperTable1Row, kPaperTable1Rows>& paper_table1();

}  // namespace hb::calib
