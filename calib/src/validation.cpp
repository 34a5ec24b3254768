#include "hb/calib/validation.hpp"

#include <algorithm>
#include <cmath>

namespace hb::calib {

ValidationResult validate(const Calibration& calibration,
                          const std::vector<std::pair<Vec3, Vec3>>& true_and_measured_nT,
                          double limit_per_axis_nT) {
  if (!std::isfinite(limit_per_axis_nT) || limit_per_axis_nT < 0.0) {
    throw CalibError("validate: limit per axis must be finite and >= 0");
  }
  ValidationResult r;
  r.limit_per_axis_nT = limit_per_axis_nT;
  r.passed = !true_and_measured_nT.empty();
  double sum_modulus = 0.0;
  for (const auto& [true_nT, measured_nT] : true_and_measured_nT) {
    ValidationVector v;
    v.true_nT = true_nT;
    v.measured_nT = measured_nT;
    v.corrected_nT = calibration.correct(measured_nT);
    v.error_nT = v.corrected_nT - true_nT;
    v.error_modulus_nT = v.error_nT.norm();
    const double max_axis = v.error_nT.cwiseAbs().maxCoeff();
    v.passed = max_axis <= limit_per_axis_nT;
    r.passed = r.passed && v.passed;
    r.max_axis_error_nT = std::max(r.max_axis_error_nT, max_axis);
    r.max_modulus_nT = std::max(r.max_modulus_nT, v.error_modulus_nT);
    sum_modulus += v.error_modulus_nT;
    r.vectors.push_back(v);
  }
  if (!r.vectors.empty()) r.mean_modulus_nT = sum_modulus / static_cast<double>(r.vectors.size());
  return r;
}

}  // namespace hb::calib
