#pragma once
// Vocabulary of the calibration library: vectors in nT in the sensor's axes (x, y, z), the
// three models of docs/calibration.md and the library's one error kind.
#include <optional>
#include <stdexcept>
#include <string>
#include <string_view>
#include <vector>

#include <Eigen/Core>

namespace hb::calib {

using Vec3 = Eigen::Vector3d;
using Mat3 = Eigen::Matrix3d;

enum class Model {
  paper,  // W = B0 + Σ_j b_·j [B_j ≠ 0] + A·B (paper eq. 6); correction A⁻¹(W − B0 − b)
  paper_no_b,  // same fit, correction A⁻¹(W − B0): reproduces the printed Table 1
  affine,      // W = o + M·B, 12 parameters over every non-zero fit step (beyond the paper)
};

// "paper", "paper-no-b", "affine": the names recipes, documents and the command line use.
const char* to_string(Model model);
std::optional<Model> model_from_string(std::string_view name);
// Every model, in the order above.
std::vector<Model> all_models();
// "paper, paper-no-b, affine", for messages.
std::string known_models();

// How the field-on offsets are referenced (docs/calibration.md "Estimators"). The sensor's
// offset is redrawn at every power-up, so an intercept measured against the mean of all
// zero-field sessions carries the offset of the sweep's own session; referencing it to the
// zero-field mean of that same power session removes it.
enum class Estimator {
  session_referenced,  // b_ij against the zero-field mean of the sweep's own power session
  paper,               // b_ij against B0, the mean of every session (the paper's eq. 8–10)
};
// "session-referenced", "paper".
const char* to_string(Estimator estimator);
std::optional<Estimator> estimator_from_string(std::string_view name);
std::string known_estimators();

// Every failure of this library: data that cannot support the requested fit or correction.
// The message names what is missing, e.g. "axis y: needs at least 2 distinct non-zero
// levels, got 1".
class CalibError : public std::runtime_error {
 public:
  explicit CalibError(const std::string& what) : std::runtime_error(what) {}
};

// "x", "y", "z" for messages.
const char* axis_name(int axis);

}  // namespace hb::calib
