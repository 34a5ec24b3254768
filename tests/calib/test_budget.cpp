// The uncertainty budget (docs/calibration.md "Uncertainty budget"): coverage factors from
// Student's t, Welch–Satterthwaite, the decomposition of A, the session-referenced estimator,
// the station's Type-B terms and the corrected reading's Jacobian, each against a value that
// follows from its definition.
#include <gtest/gtest.h>

#include <cmath>
#include <random>

#include <Eigen/Geometry>

#include "hb/calib/fit.hpp"
#include "hb/calib/paper_data.hpp"
#include "hb/calib/uncertainty.hpp"
#include "synthetic.hpp"

namespace hb::calib {
namespace {

constexpr double kPi = 3.14159265358979323846;

TEST(Budget, CoverageFactorsAreStudentsTQuantiles) {
  // Tables of t_0.975: ν = 1: 12.706, 9: 2.262, 30: 2.042; normal: 1.960.
  EXPECT_NEAR(coverage_factor(1.0), 12.7062, 1e-4);
  EXPECT_NEAR(coverage_factor(9.0), 2.2622, 1e-4);
  EXPECT_NEAR(coverage_factor(30.0), 2.0423, 1e-4);
  EXPECT_NEAR(coverage_factor(kInfiniteDof), 1.95996, 1e-5);
  EXPECT_THROW(coverage_factor(0.5), CalibError);
}

TEST(Budget, WelchSatterthwaiteCombinesDegreesOfFreedom) {
  // Two equal variances of 9 dof each: ν = (2v)² / (2v²/9) = 18. A Type-B term adds
  // variance but no 1/ν: ν = (3v)²/(2v²/9) = 40.5.
  const Figure two = combine({{4.0, 9.0, true, {}}, {4.0, 9.0, true, {}}});
  EXPECT_DOUBLE_EQ(two.u, std::sqrt(8.0));
  EXPECT_NEAR(two.dof, 18.0, 1e-12);
  EXPECT_NEAR(two.U, coverage_factor(18.0) * std::sqrt(8.0), 1e-12);
  const Figure three =
      combine({{4.0, 9.0, true, {}}, {4.0, 9.0, true, {}}, {4.0, kInfiniteDof, true, {}}});
  EXPECT_NEAR(three.dof, 40.5, 1e-12);
  EXPECT_FALSE(combine({{4.0, 9.0, true, {}}, {0.0, kInfiniteDof, false, {}}}).determined());
}

Mat3 rotation(const Vec3& axis_angle_rad) {
  return Eigen::AngleAxisd(axis_angle_rad.norm(), axis_angle_rad.normalized()).toRotationMatrix();
}

TEST(Budget, TermsFromOneSpreadKeepThatSpreadsDegreesOfFreedom) {
  // B0's term s²/K and a new power-up's offset s² both come from the K = 10 sessions' spread:
  // one estimate, 9 dof. Taken as independent, Welch–Satterthwaite would give
  // (1.1 s²)² / ((0.1 s²)²/9 + (s²)²/9) = 10.78 dof.
  const double s2 = 4.0, K = 10.0;
  const Figure apart = combine({{s2 / K, K - 1.0, true, {}}, {s2, K - 1.0, true, {}}});
  EXPECT_NEAR(apart.dof, 1.21 * 9.0 / 1.01, 1e-9);
  const Figure together =
      combine({{s2 / K, K - 1.0, true, "spread"}, {s2, K - 1.0, true, "spread"}});
  EXPECT_DOUBLE_EQ(together.u, apart.u);
  EXPECT_NEAR(together.dof, 9.0, 1e-12);
  EXPECT_NEAR(together.k, 2.2622, 1e-4);
  // An independent term still adds its own share.
  const Figure with_noise = combine(
      {{s2 / K, K - 1.0, true, "spread"}, {s2, K - 1.0, true, "spread"}, {1.0, 4.0, true, {}}});
  EXPECT_NEAR(with_noise.dof, std::pow(s2 * 1.1 + 1.0, 2) / (std::pow(s2 * 1.1, 2) / 9.0 + 0.25),
              1e-9);
}

TEST(Budget, ACorrectedReadingAfterAPowerUpHasTheSessionsDegreesOfFreedom) {
  // A quiet sensor (0.01 nT a sample) whose power-up offsets vary by 3 nT: a zero-field
  // reading after a fresh power-up carries B0's s²/K and the new offset's s², both from the
  // same ten sessions, so its dof is the sessions' 9 (and a hair more from the noise).
  testing::RunShape shape;
  shape.levels_nT = testing::paper_levels();
  shape.sample_sigma_nT = 0.01;
  std::mt19937_64 rng(7);
  const auto obs = testing::make_run(testing::Truth{}, shape, &rng);
  const FitResult r = fit(Model::paper, obs);
  ASSERT_DOUBLE_EQ(r.repeatability_dof, 9.0);
  const Vec3 W = r.calibration.B0_nT();
  const auto u = correction_uncertainty(r.calibration, r.components, W,
                                        reading_terms(r, Vec3::Constant(1e-4), 99.0));
  for (const auto& f : u) {
    EXPECT_GE(f.dof, 9.0);
    EXPECT_LT(f.dof, 9.2);
  }
}

TEST(Budget, TheDecompositionRecoversScaleAnglesAndRotation) {
  // Sensing directions: x along the coil's x, y tilted 0.3° towards x in the xy plane, z
  // orthogonal to both; then the whole frame rotated; scales 0.96, 0.95, 0.97.
  const double t = 0.3 * kPi / 180.0;
  Mat3 N;
  N << 1, 0, 0,  //
      std::sin(t), std::cos(t), 0, 0, 0, 1;
  const Vec3 w(0.004, -0.002, 0.01);  // rad
  const Mat3 R = rotation(w);
  const Vec3 scale(0.96, 0.95, 0.97);
  const Mat3 A = scale.asDiagonal() * N * R.transpose();
  const Decomposition d = decompose(A);
  EXPECT_LT((d.scale - scale).cwiseAbs().maxCoeff(), 1e-12);
  // 90° minus the angle between n_x and n_y is the tilt; the other pairs are orthogonal.
  EXPECT_NEAR(d.non_orthogonality_deg(2), 0.3, 1e-9);
  EXPECT_NEAR(d.non_orthogonality_deg(0), 0.0, 1e-9);
  EXPECT_NEAR(d.non_orthogonality_deg(1), 0.0, 1e-9);
  // A pure rotation of the sensor: its frame's axes are the rows of A, and the misalignment is
  // that rotation's vector (up to the sign convention of which frame is carried to which).
  const Decomposition identity = decompose(Mat3::Identity());
  EXPECT_LT(identity.misalignment_deg.norm(), 1e-12);
  const Decomposition rotated = decompose(R.transpose());
  EXPECT_LT((rotated.misalignment_deg.cwiseAbs() - w.cwiseAbs() * 180.0 / kPi).norm(), 1e-9);
}

TEST(Budget, ThePapersAReadsAsScaleAndNonOrthogonality) {
  // Row norms, and 90° minus the angles between the normalised rows, worked out by hand from
  // the printed eq. 11.
  const Decomposition d = decompose(paper_A());
  EXPECT_NEAR(d.scale(0), 0.9601495, 1e-7);
  EXPECT_NEAR(d.scale(1), 0.9476106, 1e-7);
  EXPECT_NEAR(d.scale(2), 0.9673287, 1e-7);
  EXPECT_NEAR(d.non_orthogonality_deg(0), 3.0829966, 1e-6);
  EXPECT_NEAR(d.non_orthogonality_deg(1), -0.3944228, 1e-6);
  EXPECT_NEAR(d.non_orthogonality_deg(2), -1.1247083, 1e-6);
}

TEST(Budget, TheCorrectionJacobianMatchesFiniteDifferences) {
  const Mat3 b_ij = (Mat3() << -4, 2.5, -7, 9, -3, 1.5, 0.5, 6, -12).finished();
  const Vec3 B0(150, -820, 410);
  const Mat3 A = paper_A();
  const Vec3 W(2000, -1500, 3500);
  const auto J = correction_jacobian(Calibration::from_b_ij(Model::paper, B0, b_ij, A), W);
  const double h = 1e-4;
  for (int p = 0; p < kParameters; ++p) {
    auto shifted = [&](double by) {
      Vec3 b0 = B0;
      Mat3 b = b_ij, a = A;
      if (p < 3)
        b0(p) += by;
      else if (p < 12)
        b((p - 3) / 3, (p - 3) % 3) += by;
      else
        a((p - 12) / 3, (p - 12) % 3) += by * 1e-2;  // A's elements are of order 1
      return Calibration::from_b_ij(Model::paper, b0, b, a).correct(W);
    };
    // Steps of 1e-4 nT and 1e-6 in A: round-off of B̂ (~1e-13 nT) stays below 1e-7 of the
    // derivative, and the curvature's error (~δA²·|B̂|) below 1e-8.
    const double scale = p < 12 ? 1.0 : 1e-2;
    const Vec3 numeric = (shifted(h) - shifted(-h)) / (2 * h * scale);
    for (int c = 0; c < 3; ++c)
      EXPECT_NEAR(J[static_cast<std::size_t>(c)](p), numeric(c),
                  1e-6 * std::max(1.0, std::abs(numeric(c))))
          << p << " " << c;
  }
}

// Zero-field sessions in power sessions 0..K−1, then the sweeps in the power session of the
// last one, whose offset is large: the session-referenced intercepts do not see it, the
// paper's carry it whole.
std::vector<Observation> referenced_run(double sweep_offset_nT) {
  testing::Truth truth;
  std::vector<Observation> obs;
  for (int k = 0; k < 4; ++k) {
    Observation o;
    o.role = Role::zero_field;
    o.session = k;
    o.power_session = k;
    // A spread of ±1 nT about B0, and the last session's offset on top.
    const double d = (k % 2 == 0 ? 1.0 : -1.0) + (k == 3 ? sweep_offset_nT : 0.0);
    o.stats = testing::stats_of(truth.B0_nT + Vec3::Constant(d), 5.0, 1200);
    obs.push_back(o);
  }
  for (int j = 0; j < 3; ++j)
    for (double level : testing::paper_levels()) {
      Observation o;
      o.role = Role::fit;
      o.applied_nT(j) = level;
      o.power_session = 3;
      o.stats = testing::stats_of(truth.W(o.applied_nT) + Vec3::Constant(-1.0 + sweep_offset_nT),
                                  5.0, 100);
      obs.push_back(o);
    }
  return obs;
}

TEST(Budget, SessionReferencedInterceptsDoNotCarryTheSweepSessionsOffset) {
  const testing::Truth truth;
  const double offset = 30.0;
  const auto obs = referenced_run(offset);
  const FitResult referenced = fit(Model::paper, obs);
  FitOptions paper_way;
  paper_way.estimator = Estimator::paper;
  const FitResult paper = fit(Model::paper, obs, paper_way);
  // Exact data: the referenced intercepts are the truth; the paper's carry the sweep
  // session's offset relative to B0, (30 − 1) − 30/4 = 21.5 nT, on every b_ij.
  const Mat3 err_ref = *referenced.calibration.b_ij_nT() - truth.b_ij_nT;
  const Mat3 err_paper = *paper.calibration.b_ij_nT() - truth.b_ij_nT;
  EXPECT_LT(err_ref.cwiseAbs().maxCoeff(), 1e-9);
  EXPECT_NEAR(err_paper.minCoeff(), 29.0 - offset / 4.0, 1e-9);
  EXPECT_NEAR(err_paper.maxCoeff(), 29.0 - offset / 4.0, 1e-9);
  EXPECT_EQ(referenced.estimator, Estimator::session_referenced);
  // The referenced b_ij's 1σ: its line and the noise of the session's zero mean, no spread.
  EXPECT_LT(referenced.b_ij_sigma_nT.maxCoeff(), 1.0);
  EXPECT_GT(paper.b_ij_sigma_nT.minCoeff(), referenced.b_ij_sigma_nT.maxCoeff());
  EXPECT_TRUE(referenced.diagnostics.empty()) << referenced.diagnostics.front().message;
}

TEST(Budget, AZeroStandardErrorIsWeightedLikeItsLineNotTakenAsNoNoise) {
  // Every sem of this run is 5/√100 = 0.5 nT; one dwell read the same count all along y.
  std::mt19937_64 rng(3);
  testing::RunShape shape;
  shape.levels_nT = testing::paper_levels();
  const auto original = testing::make_run(testing::Truth{}, shape, &rng);
  auto quiet = original;
  Observation* step = nullptr;
  for (auto& o : quiet)
    if (o.role == Role::fit && step == nullptr) step = &o;
  ASSERT_NE(step, nullptr);
  step->step = 7;
  step->stats.sem_nT(1) = 0.0;
  const FitResult a = fit(Model::paper, original);
  const FitResult b = fit(Model::paper, quiet);
  // Weighted with the line's median sem (0.5 nT): the same fit, figures and all, as if it
  // had read its noise; the whole fit did not go unweighted.
  EXPECT_LT((*b.calibration.b_ij_nT() - *a.calibration.b_ij_nT()).cwiseAbs().maxCoeff(), 1e-12);
  EXPECT_LT((b.A_sigma - a.A_sigma).cwiseAbs().maxCoeff(), 1e-15);
  EXPECT_LT((b.b_ij_sigma_nT - a.b_ij_sigma_nT).cwiseAbs().maxCoeff(), 1e-12);
  ASSERT_FALSE(b.diagnostics.empty());
  EXPECT_EQ(b.diagnostics.front().code, "zero_sem");
  EXPECT_EQ(b.diagnostics.front().step, 7);
  EXPECT_NE(b.diagnostics.front().message.find("axis y"), std::string::npos)
      << b.diagnostics.front().message;
}

TEST(Budget, ASweepInASessionWithoutZeroFallsBackToB0AndSaysSo) {
  auto obs = referenced_run(0.0);
  for (auto& o : obs)
    if (o.role == Role::fit) o.power_session = 7;
  const FitResult r = fit(Model::paper, obs);
  ASSERT_FALSE(r.diagnostics.empty());
  EXPECT_EQ(r.diagnostics.front().code, "sweep_without_session_zero");
  // Then b_ij carries the session spread as the paper's estimator does.
  FitOptions paper_way;
  paper_way.estimator = Estimator::paper;
  EXPECT_LT((r.b_ij_sigma_nT - fit(Model::paper, obs, paper_way).b_ij_sigma_nT).norm(), 1e-9);
}

TEST(Budget, TypeBTermsEnterTheParametersTheyShould) {
  const auto obs = referenced_run(0.0);
  FitOptions o;
  o.station.coil_constant_rel = 1e-3;
  o.station.residual_field_nT = 2.0;
  o.station.orthogonality_deg = 0.01;
  const FitResult r = fit(Model::paper, obs, o);
  const Mat3& A = r.calibration.A();
  for (const auto& c : r.components) {
    if (c.source == "coil constant y") {
      // Column y of A scaled, nothing else.
      for (int i = 0; i < 3; ++i)
        EXPECT_NEAR(c.covariance(index_A(i, 1), index_A(i, 1)), std::pow(1e-3 * A(i, 1), 2), 1e-18);
      EXPECT_NEAR(c.covariance.trace(), 1e-6 * A.col(1).squaredNorm(), 1e-18);
    }
    if (c.source == "residual field z") {
      // B0 moves by A·r; b does not.
      for (int i = 0; i < 3; ++i)
        EXPECT_NEAR(c.covariance(index_B0(i), index_B0(i)), std::pow(2.0 * A(i, 2), 2), 1e-12);
      const double b_part = c.covariance.block<9, 9>(3, 3).norm();
      EXPECT_EQ(b_part, 0.0);
    }
    if (c.source == "orthogonality of coil axes xy") {
      // Off-diagonals A_ix, A_iy move by A_iy·α/2 and A_ix·α/2: for the near-diagonal A the
      // off-diagonal elements A_yx and A_xy take ~A_yy·α/2 and A_xx·α/2.
      const double u = 0.01 * kPi / 180.0;
      EXPECT_NEAR(std::sqrt(c.covariance(index_A(0, 1), index_A(0, 1))), A(0, 0) * u / 2, 1e-12);
      EXPECT_NEAR(std::sqrt(c.covariance(index_A(1, 0), index_A(1, 0))), A(1, 1) * u / 2, 1e-12);
    }
    EXPECT_EQ(c.type == 'B', std::isinf(c.dof)) << c.source;
  }
  // A corrected reading sees the residual field exactly: δB̂ = −r.
  std::vector<CovarianceComponent> only_r;
  for (const auto& c : r.components)
    if (c.source.rfind("residual field", 0) == 0) only_r.push_back(c);
  ReadingTerms none;
  none.repeatability_var_nT2 = Vec3::Zero();
  const auto u = correction_uncertainty(r.calibration, only_r, Vec3(3000, 2000, 1000), none);
  for (const auto& f : u) EXPECT_NEAR(f.u, 2.0, 1e-9);
}

// Each new Type-B term against the physics it stands for: the run made again, noise-free, with
// the error applied to the truth (a turned sensor, a weaker field at the sensor, a warmer
// sensor), moves the fitted parameters by the component's Jacobian times the error.
TEST(Budget, StatedTermsMoveTheParametersAsTheirPhysicsDoes) {
  testing::RunShape shape;
  shape.levels_nT = testing::paper_levels();
  const testing::Truth truth;
  const FitResult base = fit(Model::paper, testing::make_run(truth, shape, nullptr));
  auto component_of = [](const FitOptions& o, const std::string& source) {
    testing::RunShape sh;
    sh.levels_nT = testing::paper_levels();
    const FitResult r = fit(Model::paper, testing::make_run(testing::Truth{}, sh, nullptr), o);
    for (const auto& c : r.components)
      if (c.source == source) {
        EXPECT_EQ(c.type, 'B');
        EXPECT_TRUE(std::isinf(c.dof));
        return c;
      }
    ADD_FAILURE() << "no component " << source;
    return CovarianceComponent{};
  };
  // |δθ_p| against √C_pp for every parameter, the error being one standard uncertainty.
  // `second_order`: what the error e moves in second order, e²·max|A| for a turn.
  auto expect_moves = [&](const FitResult& moved, const CovarianceComponent& c,
                          double second_order = 0.0) {
    ParamVector d = ParamVector::Zero();
    const Calibration& a = base.calibration;
    const Calibration& b = moved.calibration;
    for (int i = 0; i < 3; ++i) {
      d(index_B0(i)) = b.B0_nT()(i) - a.B0_nT()(i);
      for (int j = 0; j < 3; ++j) {
        d(index_b(i, j)) = (*b.b_ij_nT())(i, j) - (*a.b_ij_nT())(i, j);
        d(index_A(i, j)) = b.A()(i, j) - a.A()(i, j);
      }
    }
    for (int p = 0; p < kParameters; ++p) {
      const double predicted = std::sqrt(c.covariance(p, p));
      // First order in a 1e-3 error: a relative 1e-3 of second order, plus rounding.
      EXPECT_NEAR(std::abs(d(p)), predicted, 2e-3 * predicted + second_order + 1e-12)
          << c.source << ", parameter " << parameter_names()[static_cast<std::size_t>(p)];
    }
  };
  const double u_deg = 0.05, u = u_deg * kPi / 180.0;
  {  // mounted turned by u about z: the sensor sees R·B
    FitOptions o;
    o.station.mounting_alignment_deg = u_deg;
    testing::Truth turned;
    turned.A = truth.A * Eigen::AngleAxisd(u, Vec3::UnitZ()).toRotationMatrix();
    expect_moves(fit(Model::paper, testing::make_run(turned, shape, nullptr)),
                 component_of(o, "mounting alignment about z"),
                 u * u * truth.A.cwiseAbs().maxCoeff());
  }
  {  // the field at the sensor 1e-3 weaker on y than at the centre
    FitOptions o;
    o.station.homogeneity_rel = 1e-3;
    testing::Truth weaker;
    weaker.A.col(1) *= 1.0 - 1e-3;
    expect_moves(fit(Model::paper, testing::make_run(weaker, shape, nullptr)),
                 component_of(o, "field homogeneity and position y"));
    o.station.homogeneity_rel = 0.0;
    o.station.coil_drift_rel = 1e-3;
    expect_moves(fit(Model::paper, testing::make_run(weaker, shape, nullptr)),
                 component_of(o, "coil-constant drift y"));
  }
  {  // a warmer sensor: gain of axis x up by 1e-3, offset of axis z up by 2 nT
    FitOptions o;
    o.station.temperature_scale_rel = 1e-3;
    o.station.temperature_offset_nT = 2.0;
    testing::Truth gain;
    gain.A.row(0) *= 1.0 + 1e-3;
    expect_moves(fit(Model::paper, testing::make_run(gain, shape, nullptr)),
                 component_of(o, "temperature: gain x"));
    testing::Truth offset;
    offset.B0_nT(2) += 2.0;
    expect_moves(fit(Model::paper, testing::make_run(offset, shape, nullptr)),
                 component_of(o, "temperature: offset z"));
  }
}

TEST(Budget, ALineOfTwoLevelsWithoutKnownNoiseIsNotDetermined) {
  // Means without a sem (a sensor that read one unrounded value throughout) on two levels: no
  // residual is left, so nothing tells the lines' noise.
  testing::RunShape shape;
  shape.levels_nT = {2000.0, 5000.0};
  const FitResult r = fit(Model::paper, testing::make_run(testing::Truth{}, shape, nullptr));
  EXPECT_TRUE(std::isinf(r.A_sigma(0, 0)));
  bool said = false;
  for (const auto& d : r.diagnostics) said = said || d.code == "not_determined";
  EXPECT_TRUE(said);
  EXPECT_TRUE(std::isnan(parameter_budget(r.calibration.A(), r.components).U.A(0, 0)));
}

TEST(Budget, OneZeroFieldSessionLeavesTheRepeatabilityUndeterminedUnlessTheStationGivesIt) {
  auto obs = referenced_run(0.0);
  obs.erase(obs.begin(), obs.begin() + 3);  // the sweeps' own session only
  const FitResult r = fit(Model::paper, obs);
  EXPECT_FALSE(r.repeatability_sd_nT);
  ASSERT_FALSE(r.diagnostics.empty());
  EXPECT_EQ(r.diagnostics.front().code, "single_session");
  const auto budget = parameter_budget(r.calibration.A(), r.components);
  EXPECT_TRUE(std::isnan(budget.U.B0_nT(0)));
  EXPECT_TRUE(std::isfinite(budget.U.b_ij_nT(0, 0)));  // referenced: no spread needed
  EXPECT_TRUE(std::isfinite(budget.U.A(0, 0)));
  FitOptions o;
  o.station.sensor_repeatability_nT = 3.0;
  const FitResult s = fit(Model::paper, obs, o);
  ASSERT_TRUE(s.repeatability_sd_nT);
  EXPECT_EQ(*s.repeatability_sd_nT, Vec3::Constant(3.0));
  const auto b = parameter_budget(s.calibration.A(), s.components);
  EXPECT_NEAR(b.u.B0_nT(0), std::hypot(r.B0_sigma_nT(0), 3.0), 1e-9);
}

}  // namespace
}  // namespace hb::calib
