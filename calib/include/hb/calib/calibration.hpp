#pragma once
// A calibration: the parameters of one model and its correction of readings.
#include <optional>

#include <Eigen/QR>

#include "hb/calib/types.hpp"

namespace hb::calib {

// Immutable once built, so the factorisation of A made by the constructor stays valid.
// For Model::affine the offset o is held in B0_nT(), M in A() and b is zero.
class Calibration {
 public:
  // b given as the paper's row sums b_i = Σ_j b_ij (eq. 6); b_ij unknown.
  Calibration(Model model, const Vec3& B0_nT, const Vec3& b_nT, const Mat3& A);
  // b given per excitation axis: b_ij is the extra shift on output i caused by input on j
  // (eq. 8–10); b is its row sum.
  static Calibration from_b_ij(Model model, const Vec3& B0_nT, const Mat3& b_ij_nT, const Mat3& A);
  // W = o + M·B.
  static Calibration affine(const Vec3& offset_nT, const Mat3& M);

  Model model() const { return model_; }
  const Vec3& B0_nT() const { return B0_nT_; }
  const Vec3& b_nT() const { return b_nT_; }
  const std::optional<Mat3>& b_ij_nT() const { return b_ij_nT_; }
  const Mat3& A() const { return A_; }

  // Field estimate from a reading, for a field on all three axes (every real use and every
  // Table-1 vector): paper A⁻¹(W − B0 − b), paper-no-b A⁻¹(W − B0), affine M⁻¹(W − o).
  Vec3 correct(const Vec3& W_nT) const;
  // The reading the model predicts for an applied field: paper eq. 6 with the b term per
  // excitation axis (Σ_j b_ij [B_j ≠ 0], or b when B ≠ 0 if b_ij is unknown); paper-no-b
  // B0 + A·B; affine o + M·B. correct(forward(B)) == B for B on all three axes.
  Vec3 forward(const Vec3& B_nT) const;
  // 2-norm condition number of A (or M).
  double cond_A() const { return cond_A_; }

 private:
  Calibration(Model model, const Vec3& B0_nT, const Vec3& b_nT, std::optional<Mat3> b_ij_nT,
              const Mat3& A);

  Model model_;
  Vec3 B0_nT_;
  Vec3 b_nT_;
  std::optional<Mat3> b_ij_nT_;
  Mat3 A_;
  Eigen::ColPivHouseholderQR<Mat3> A_qr_;
  double cond_A_;
};

}  // namespace hb::calib
