#pragma once
// Vocabulary of the calibration library: vectors in nT in the sensor's axes (x, y, z) and the
// library's one error kind; the names of models, estimators and roles are in names.hpp.
#include <optional>
#include <stdexcept>
#include <string>
#include <string_view>
#include <vector>

#include <Eigen/Core>

#include "hb/calib/names.hpp"

namespace hb::calib {

using Vec3 = Eigen::Vector3d;
using Mat3 = Eigen::Matrix3d;

// Every failure of this library: data that cannot support the requested fit or correction.
// The message names what is missing, e.g. "axis y: needs at least 2 distinct non-zero
// levels, got 1".
class CalibError : public std::runtime_error {
 public:
  explicit CalibError(const std::string& what) : std::runtime_error(what) {}
};

}  // namespace hb::calib
