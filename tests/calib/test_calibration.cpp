#include <limits>
#include <random>

#include <gtest/gtest.h>

#include "hb/calib/calibration.hpp"
#include "synthetic.hpp"

namespace hb::calib {
namespace {

TEST(Model, NamesRoundTrip) {
  for (Model m : {Model::paper, Model::paper_no_b, Model::affine}) {
    EXPECT_EQ(model_from_string(to_string(m)), m);
  }
  EXPECT_STREQ(to_string(Model::paper_no_b), "paper-no-b");
  EXPECT_EQ(model_from_string("paper_no_b"), std::nullopt);
  EXPECT_EQ(model_from_string(""), std::nullopt);
}

TEST(Calibration, ForwardThenCorrectRoundTripsForEveryModel) {
  const testing::Truth t;
  const Calibration with_bij = Calibration::from_b_ij(Model::paper, t.B0_nT, t.b_ij_nT, t.A);
  const Calibration with_b(Model::paper, t.B0_nT, Vec3(t.b_ij_nT.rowwise().sum()), t.A);
  const Calibration no_b = Calibration::from_b_ij(Model::paper_no_b, t.B0_nT, t.b_ij_nT, t.A);
  const Calibration affine = Calibration::affine(t.B0_nT, t.A);
  std::mt19937_64 rng(20110905);
  std::uniform_real_distribution<double> level(-50000.0, 50000.0);
  for (int k = 0; k < 200; ++k) {
    const Vec3 B(level(rng), level(rng), level(rng));
    for (const Calibration* c : {&with_bij, &with_b, &no_b, &affine}) {
      EXPECT_LE((c->correct(c->forward(B)) - B).cwiseAbs().maxCoeff(), 1e-6)
          << to_string(c->model());
    }
  }
}

TEST(Calibration, ForwardSwitchesBPerExcitedAxis) {
  const testing::Truth t;
  const Calibration c = Calibration::from_b_ij(Model::paper, t.B0_nT, t.b_ij_nT, t.A);
  EXPECT_EQ(c.b_nT(), Vec3(t.b_ij_nT.rowwise().sum()));
  const Vec3 Bx(3000, 0, 0), Byz(0, -700, 1200);
  EXPECT_LE((c.forward(Bx) - t.W(Bx)).norm(), 1e-9);
  EXPECT_LE((c.forward(Byz) - t.W(Byz)).norm(), 1e-9);
  EXPECT_EQ(c.forward(Vec3::Zero()), t.B0_nT);  // eq. 6: no b without a field
  // Without b_ij, any non-zero field switches on the whole b (eq. 6).
  const Calibration rows(Model::paper, t.B0_nT, c.b_nT(), t.A);
  EXPECT_LE((rows.forward(Bx) - (t.B0_nT + c.b_nT() + t.A * Bx)).norm(), 1e-9);
  // paper-no-b predicts and corrects without b.
  const Calibration no_b = Calibration::from_b_ij(Model::paper_no_b, t.B0_nT, t.b_ij_nT, t.A);
  EXPECT_LE((no_b.forward(Bx) - (t.B0_nT + t.A * Bx)).norm(), 1e-9);
}

TEST(Calibration, RefusesSingularOrNonFiniteParameters) {
  Mat3 singular = Mat3::Identity();
  singular.row(2) = singular.row(0) + singular.row(1);
  EXPECT_THROW(Calibration(Model::paper, Vec3::Zero(), Vec3::Zero(), singular), CalibError);
  Vec3 nan_b0 = Vec3::Zero();
  nan_b0.y() = std::numeric_limits<double>::quiet_NaN();
  EXPECT_THROW(Calibration::affine(nan_b0, Mat3::Identity()), CalibError);
  EXPECT_THROW(Calibration(Model::affine, Vec3::Zero(), Vec3::Ones(), Mat3::Identity()),
               CalibError);
  const Calibration ok = Calibration::affine(Vec3::Zero(), 2.0 * Mat3::Identity());
  EXPECT_DOUBLE_EQ(ok.cond_A(), 1.0);
  EXPECT_THROW(ok.correct(Vec3::Constant(std::numeric_limits<double>::infinity())), CalibError);
}

}  // namespace
}  // namespace hb::calib
