#pragma once
// Vocabulary of the calibration library: vectors in nT in the sensor's axes (x, y, z) and the
// library's one error kind; the names of models, estimators and roles are in names.hpp.
#include <array>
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

// The one crossing between the bench's plain vectors (instruments, sequencer, store: three
// doubles in an array) and the calibration's Eigen vectors.
using Array3 = std::array<double, 3>;
inline Vec3 to_vec3(const Array3& a) { return {a[0], a[1], a[2]}; }
inline Array3 to_array3(const Vec3& v) { return {v[0], v[1], v[2]}; }

// Every failure of this library: data that cannot support the requested fit or correction.
// The message names what is missing, e.g. "axis y: needs at least 2 distinct non-zero
// levels, got 1".
class CalibError : public std::runtime_error {
 public:
  explicit CalibError(const std::string& what) : std::runtime_error(what) {}
};

}  // namespace hb::calib
