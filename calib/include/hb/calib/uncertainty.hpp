#pragma once
// The uncertainty budget of a calibration in the manner of the GUM (JCGM 100): every source
// is a covariance over the parameters with its degrees of freedom; a derived quantity (b_i,
// the decomposition of A, a corrected reading) is propagated through its Jacobian, the
// sources combine by Welch–Satterthwaite, and the coverage factor is Student's t at 95 %
// (docs/calibration.md "Uncertainty budget").
#include <array>
#include <limits>
#include <optional>
#include <string>
#include <vector>

#include "hb/calib/calibration.hpp"
#include "hb/calib/types.hpp"

namespace hb::calib {

// The parameter vector: B0 (the offset o for affine), b_ij row by row, A (M) row by row.
inline constexpr int kParameters = 21;
constexpr int index_B0(int i) { return i; }
constexpr int index_b(int i, int j) { return 3 + 3 * i + j; }
constexpr int index_A(int i, int j) { return 12 + 3 * i + j; }
// "B0_x", "b_yz", "A_zx": the names of the covariance's rows in a document.
std::vector<std::string> parameter_names();

using ParamVector = Eigen::Matrix<double, kParameters, 1>;
using ParamCovariance = Eigen::Matrix<double, kParameters, kParameters>;

inline constexpr double kInfiniteDof = std::numeric_limits<double>::infinity();

// One source of uncertainty. Type A: evaluated from this run's data, with finite degrees of
// freedom; Type B: from the station's stated standard uncertainties, dof infinite.
struct CovarianceComponent {
  std::string source;  // "line z<-y", "zero-field sessions", "coil constant x", ...
  char type = 'A';
  double dof = kInfiniteDof;
  ParamCovariance covariance = ParamCovariance::Zero();
  // Parameters this source bears on but cannot evaluate (a session spread from one
  // session; a line of two levels without known noise, whose entries are then +inf):
  // anything that depends on them is "not determined".
  std::vector<int> undetermined;
  // Sources evaluated from one and the same spread (s²/K for B0 and s² for the offset a
  // power-up draws both come from the zero-field sessions' spread) share a group: their
  // variances are one estimate with one dof, so Welch–Satterthwaite takes them together.
  // Empty: independent of every other source.
  std::string group;
};

// The group of every source evaluated from the zero-field sessions' spread.
inline constexpr const char* kSessionSpreadGroup = "zero-field sessions' spread";

// A value's standard uncertainty u, effective degrees of freedom, coverage factor and
// expanded uncertainty U = k·u. NaN where not determined.
struct Figure {
  double u = 0.0;
  double dof = kInfiniteDof;
  double k = 0.0;
  double U = 0.0;
  bool determined() const { return u == u; }
};

// Student's t quantile for a two-sided coverage `p` (0.95 → k = 1.96 for infinite dof,
// 2.262 for 9). dof below 1 is refused (CalibError); infinite dof gives the normal quantile.
double coverage_factor(double dof, double p = 0.95);

// One variance and its dof, from a source that is not a parameter (a reading's noise).
struct VarianceTerm {
  double variance = 0.0;
  double dof = kInfiniteDof;
  bool determined = true;
  std::string group;  // as CovarianceComponent::group
};
// Σ variances, Welch–Satterthwaite dof, k at 95 % and U; NaN figures if any term is not
// determined. Terms with zero variance do not count; terms of one group are summed first and
// enter as one term with the group's (smallest) dof.
Figure combine(const std::vector<VarianceTerm>& terms);
// The variance of Jᵀθ from each component, then combine().
std::vector<VarianceTerm> project(const ParamVector& J,
                                  const std::vector<CovarianceComponent>& components);
Figure figure_of(const ParamVector& J, const std::vector<CovarianceComponent>& components);

// The sum of the components: what is exported as the covariance, and whose diagonal gives the
// 1σ figures (+inf for a line without known noise; a source that cannot be evaluated, such as
// an unmeasured repeatability, adds nothing here and makes the expanded figures null).
ParamCovariance total_covariance(const std::vector<CovarianceComponent>& components);

// Figures in the shape of the parameters.
struct ParameterFigureSet {
  Vec3 B0_nT = Vec3::Zero();
  Vec3 b_nT = Vec3::Zero();
  Mat3 b_ij_nT = Mat3::Zero();
  Mat3 A = Mat3::Zero();
};

// A as a metrologist reads it: A = diag(scale)·N, whose rows are the unit sensing directions
// n_x, n_y, n_z in the coil frame. non_orthogonality_deg: 90° minus the angle between the
// sensing directions of (y, z), (z, x), (x, y). misalignment_deg: the rotation vector, in
// degrees, that carries the coil frame to the orthonormal sensor frame built from them
// (x along n_x, y in the plane of n_x and n_y).
struct Decomposition {
  Vec3 scale = Vec3::Ones();
  Vec3 non_orthogonality_deg = Vec3::Zero();
  Vec3 misalignment_deg = Vec3::Zero();
};
Decomposition decompose(const Mat3& A);
// The nine values in the order scale, non-orthogonality, misalignment.
Eigen::Matrix<double, 9, 1> decomposition_vector(const Mat3& A);

struct DecompositionFigures {
  Decomposition u, dof, k, U;
};

// Every parameter's budget: u, dof, k and U, and those of b_i = Σ_j b_ij and of the
// decomposition of A (by a numerical Jacobian; A is near the identity, so central differences
// of 1e-7 are exact to ~1e-9 relative).
struct ParameterBudget {
  ParameterFigureSet u, dof, k, U;
  DecompositionFigures decomposition;
};
ParameterBudget parameter_budget(const Mat3& A, const std::vector<CovarianceComponent>& components);

// What a corrected reading carries besides the calibration's parameters, in the sensor's
// axes: its own noise (a dwell's sem², or one reading's sample variance) and the power-up
// repeatability of the sensor's offset, which every new power-up redraws and no calibration
// can remove (unknown when the run had one zero-field session and the station states none).
struct ReadingTerms {
  Vec3 noise_var_nT2 = Vec3::Zero();
  double noise_dof = kInfiniteDof;
  std::optional<Vec3> repeatability_var_nT2;
  double repeatability_dof = kInfiniteDof;
  std::string repeatability_group;  // kSessionSpreadGroup when the sessions' spread gave it
};

// ∂ correct(W)_c / ∂θ for c = x, y, z: through B0 (−A⁻¹), b_ij (−A⁻¹ e_i, every j, for the
// paper model's correction of a field on all three axes) and A (−A⁻¹ e_k B̂_l).
std::array<ParamVector, 3> correction_jacobian(const Calibration& calibration, const Vec3& W_nT);
// u, dof, k, U of each component of correct(W).
std::array<Figure, 3> correction_uncertainty(const Calibration& calibration,
                                             const std::vector<CovarianceComponent>& components,
                                             const Vec3& W_nT, const ReadingTerms& reading);

}  // namespace hb::calib
