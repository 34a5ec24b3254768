#include "hb/calib/calibration.hpp"

#include <cmath>
#include <limits>
#include <string>
#include <utility>

#include <Eigen/SVD>

namespace hb::calib {
namespace {

// Beyond this the correction keeps fewer than ~4 of double's 16 digits; no real sensor's
// A comes near it, so it means a broken fit or a typo in a stored calibration.
constexpr double kMaxCondA = 1e12;

double condition_number(const Mat3& A) {
  const Vec3 s = Eigen::JacobiSVD<Mat3>(A).singularValues();
  return s(2) > 0.0 ? s(0) / s(2) : std::numeric_limits<double>::infinity();
}

}  // namespace

Calibration::Calibration(Model model, const Vec3& B0_nT, const Vec3& b_nT,
                         std::optional<Mat3> b_ij_nT, const Mat3& A)
    : model_(model), B0_nT_(B0_nT), b_nT_(b_nT), b_ij_nT_(std::move(b_ij_nT)), A_(A) {
  if (!B0_nT_.allFinite() || !b_nT_.allFinite() || !A_.allFinite() ||
      (b_ij_nT_ && !b_ij_nT_->allFinite())) {
    throw CalibError(std::string(to_string(model)) + ": calibration has a non-finite value");
  }
  if (model_ == Model::affine && (!b_nT_.isZero(0.0) || b_ij_nT_)) {
    throw CalibError("affine: the model has no b term");
  }
  cond_A_ = condition_number(A_);
  if (!(cond_A_ <= kMaxCondA)) {
    throw CalibError(std::string(to_string(model)) + ": A is singular (cond " +
                     std::to_string(cond_A_) + ")");
  }
  A_qr_.compute(A_);
}

Calibration::Calibration(Model model, const Vec3& B0_nT, const Vec3& b_nT, const Mat3& A)
    : Calibration(model, B0_nT, b_nT, std::nullopt, A) {}

Calibration Calibration::from_b_ij(Model model, const Vec3& B0_nT, const Mat3& b_ij_nT,
                                   const Mat3& A) {
  return Calibration(model, B0_nT, b_ij_nT.rowwise().sum(), b_ij_nT, A);
}

Calibration Calibration::affine(const Vec3& offset_nT, const Mat3& M) {
  return Calibration(Model::affine, offset_nT, Vec3::Zero(), std::nullopt, M);
}

Vec3 Calibration::correct(const Vec3& W_nT) const {
  if (!W_nT.allFinite()) throw CalibError("correct: reading is not finite");
  // Eq. 6 inverted for a field with all three components non-zero, where sign(B) = 1.
  const Vec3 shift = model_ == Model::paper ? Vec3(B0_nT_ + b_nT_) : B0_nT_;
  return A_qr_.solve(W_nT - shift);
}

Vec3 Calibration::forward(const Vec3& B_nT) const {
  Vec3 W = B0_nT_ + A_ * B_nT;
  if (model_ != Model::paper) return W;
  if (b_ij_nT_) {
    // b_ij is switched on by input on axis j alone (eq. 8–10).
    for (int j = 0; j < 3; ++j) {
      if (B_nT(j) != 0.0) W += b_ij_nT_->col(j);
    }
  } else if (!B_nT.isZero(0.0)) {
    W += b_nT_;  // eq. 6: sign(B) = 1 for any non-zero B
  }
  return W;
}

}  // namespace hb::calib
