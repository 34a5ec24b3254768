#pragma once
// The paper's Table-1 validation (docs/calibration.md "Validation").
#include <utility>
#include <vector>

#include "hb/calib/calibration.hpp"

namespace hb::calib {

struct ValidationVector {
  Vec3 true_nT = Vec3::Zero();
  Vec3 measured_nT = Vec3::Zero();
  Vec3 corrected_nT = Vec3::Zero();
  Vec3 error_nT = Vec3::Zero();  // corrected − true
  double error_modulus_nT = 0.0;
  bool passed = false;  // every |error_i| ≤ limit
};

struct ValidationResult {
  double limit_per_axis_nT = 0.0;
  std::vector<ValidationVector> vectors;
  bool passed = false;  // at least one vector, and every vector passed
  double max_axis_error_nT = 0.0;
  double mean_modulus_nT = 0.0;  // 0 without vectors
  double max_modulus_nT = 0.0;
};

// Corrects every measured vector with `calibration` and compares it with the true one.
// Throws CalibError for a negative or non-finite limit.
ValidationResult validate(const Calibration& calibration,
                          const std::vector<std::pair<Vec3, Vec3>>& true_and_measured_nT,
                          double limit_per_axis_nT);

}  // namespace hb::calib
