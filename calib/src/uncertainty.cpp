#include "hb/calib/uncertainty.hpp"

#include <algorithm>
#include <cmath>

#include <Eigen/Geometry>
#include <Eigen/LU>
#include <boost/math/distributions/normal.hpp>
#include <boost/math/distributions/students_t.hpp>

namespace hb::calib {

namespace {

constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();
constexpr double kDegPerRad = 180.0 / 3.14159265358979323846;

Figure not_determined() { return {kNaN, kNaN, kNaN, kNaN}; }

bool touches(const ParamVector& J, const std::vector<int>& indices) {
  return std::any_of(indices.begin(), indices.end(), [&](int p) { return J(p) != 0.0; });
}

}  // namespace

std::vector<std::string> parameter_names() {
  std::vector<std::string> names;
  for (int i = 0; i < 3; ++i) names.push_back(std::string("B0_") + axis_name(i));
  for (const char* family : {"b_", "A_"})
    for (int i = 0; i < 3; ++i)
      for (int j = 0; j < 3; ++j)
        names.push_back(family + std::string(axis_name(i)) + axis_name(j));
  return names;
}

double coverage_factor(double dof, double p) {
  if (!(dof >= 1.0)) throw CalibError("coverage factor: needs at least 1 degree of freedom");
  const double tail = 0.5 + p / 2.0;
  if (std::isinf(dof)) return boost::math::quantile(boost::math::normal(), tail);
  return boost::math::quantile(boost::math::students_t(dof), tail);
}

Figure combine(const std::vector<VarianceTerm>& terms) {
  // One term per group: estimates from one spread are not independent, and counting them as
  // separate terms would give Welch–Satterthwaite more degrees of freedom than the spread has.
  std::vector<VarianceTerm> merged;
  for (const auto& t : terms) {
    if (!t.determined) return not_determined();
    if (t.variance <= 0.0) continue;
    auto same = t.group.empty() ? merged.end()
                                : std::find_if(merged.begin(), merged.end(),
                                               [&](const auto& m) { return m.group == t.group; });
    if (same == merged.end()) {
      merged.push_back(t);
    } else {
      same->variance += t.variance;
      same->dof = std::min(same->dof, t.dof);
    }
  }
  double var = 0.0, ws = 0.0;
  for (const auto& t : merged) {
    var += t.variance;
    if (std::isfinite(t.dof)) ws += t.variance * t.variance / t.dof;
  }
  Figure f;
  f.u = std::sqrt(var);
  if (var == 0.0) {
    f.k = coverage_factor(kInfiniteDof);
    return f;
  }
  // Welch–Satterthwaite (GUM G.4.1); below 1 dof no t quantile exists, and a source with
  // fewer than 1 dof has none to give.
  f.dof = ws > 0.0 ? std::max(1.0, var * var / ws) : kInfiniteDof;
  f.k = coverage_factor(f.dof);
  f.U = f.k * f.u;
  return f;
}

std::vector<VarianceTerm> project(const ParamVector& J,
                                  const std::vector<CovarianceComponent>& components) {
  std::vector<VarianceTerm> terms;
  for (const auto& c : components) {
    VarianceTerm t;
    t.determined = !touches(J, c.undetermined);
    if (c.undetermined.empty()) {
      t.variance = (J.transpose() * c.covariance * J).value();
    } else if (t.determined) {
      // An undetermined parameter's entries may be infinite; J does not reach them.
      ParamCovariance C = c.covariance;
      for (int p : c.undetermined) {
        C.row(p).setZero();
        C.col(p).setZero();
      }
      t.variance = (J.transpose() * C * J).value();
    }
    t.dof = c.dof;
    t.group = c.group;
    terms.push_back(t);
  }
  return terms;
}

Figure figure_of(const ParamVector& J, const std::vector<CovarianceComponent>& components) {
  return combine(project(J, components));
}

ParamCovariance total_covariance(const std::vector<CovarianceComponent>& components) {
  ParamCovariance C = ParamCovariance::Zero();
  for (const auto& c : components) C += c.covariance;
  return C;
}

Decomposition decompose(const Mat3& A) {
  Decomposition d;
  Mat3 N;
  for (int i = 0; i < 3; ++i) {
    d.scale(i) = A.row(i).norm();
    N.row(i) = A.row(i) / d.scale(i);
  }
  for (int p = 0; p < 3; ++p) {
    const int j = (p + 1) % 3, k = (p + 2) % 3;
    const double c = std::clamp(N.row(j).dot(N.row(k)), -1.0, 1.0);
    d.non_orthogonality_deg(p) = 90.0 - std::acos(c) * kDegPerRad;
  }
  // The sensor frame: x along n_x, y the part of n_y orthogonal to it, z their cross product.
  const Vec3 e1 = N.row(0).transpose();
  const Vec3 e2 = (N.row(1).transpose() - e1.dot(N.row(1).transpose()) * e1).normalized();
  Mat3 R;
  R.row(0) = e1.transpose();
  R.row(1) = e2.transpose();
  R.row(2) = e1.cross(e2).transpose();
  const Eigen::AngleAxisd aa(R);
  d.misalignment_deg = aa.angle() * kDegPerRad * aa.axis();
  return d;
}

Eigen::Matrix<double, 9, 1> decomposition_vector(const Mat3& A) {
  const Decomposition d = decompose(A);
  Eigen::Matrix<double, 9, 1> v;
  v << d.scale, d.non_orthogonality_deg, d.misalignment_deg;
  return v;
}

ParameterBudget parameter_budget(const Mat3& A,
                                 const std::vector<CovarianceComponent>& components) {
  ParameterBudget b;
  auto put = [&](const Figure& f, double& u, double& dof, double& k, double& U) {
    u = f.u;
    dof = f.dof;
    k = f.k;
    U = f.U;
  };
  auto unit = [](int p) {
    ParamVector J = ParamVector::Zero();
    J(p) = 1.0;
    return J;
  };
  for (int i = 0; i < 3; ++i) {
    put(figure_of(unit(index_B0(i)), components), b.u.B0_nT(i), b.dof.B0_nT(i), b.k.B0_nT(i),
        b.U.B0_nT(i));
    ParamVector row_sum = ParamVector::Zero();
    for (int j = 0; j < 3; ++j) {
      row_sum(index_b(i, j)) = 1.0;
      put(figure_of(unit(index_b(i, j)), components), b.u.b_ij_nT(i, j), b.dof.b_ij_nT(i, j),
          b.k.b_ij_nT(i, j), b.U.b_ij_nT(i, j));
      put(figure_of(unit(index_A(i, j)), components), b.u.A(i, j), b.dof.A(i, j), b.k.A(i, j),
          b.U.A(i, j));
    }
    put(figure_of(row_sum, components), b.u.b_nT(i), b.dof.b_nT(i), b.k.b_nT(i), b.U.b_nT(i));
  }
  // Central differences of the decomposition with respect to each element of A.
  constexpr double h = 1e-7;
  Eigen::Matrix<double, 9, kParameters> J = Eigen::Matrix<double, 9, kParameters>::Zero();
  for (int i = 0; i < 3; ++i)
    for (int j = 0; j < 3; ++j) {
      Mat3 up = A, down = A;
      up(i, j) += h;
      down(i, j) -= h;
      J.col(index_A(i, j)) = (decomposition_vector(up) - decomposition_vector(down)) / (2.0 * h);
    }
  Decomposition* parts[] = {&b.decomposition.u, &b.decomposition.dof, &b.decomposition.k,
                            &b.decomposition.U};
  for (int r = 0; r < 9; ++r) {
    const Figure f = figure_of(J.row(r).transpose(), components);
    const double values[] = {f.u, f.dof, f.k, f.U};
    for (int w = 0; w < 4; ++w) {
      Vec3* v = r < 3 ? &parts[w]->scale
                      : (r < 6 ? &parts[w]->non_orthogonality_deg : &parts[w]->misalignment_deg);
      (*v)(r % 3) = values[w];
    }
  }
  return b;
}

std::array<ParamVector, 3> correction_jacobian(const Calibration& calibration, const Vec3& W_nT) {
  const Mat3 Ainv = calibration.A().inverse();
  const Vec3 B = calibration.correct(W_nT);
  std::array<ParamVector, 3> J;
  for (int c = 0; c < 3; ++c) {
    J[c].setZero();
    for (int i = 0; i < 3; ++i) {
      J[c](index_B0(i)) = -Ainv(c, i);
      if (calibration.model() == Model::paper)
        for (int j = 0; j < 3; ++j) J[c](index_b(i, j)) = -Ainv(c, i);
      for (int l = 0; l < 3; ++l) J[c](index_A(i, l)) = -Ainv(c, i) * B(l);
    }
  }
  return J;
}

std::array<Figure, 3> correction_uncertainty(const Calibration& calibration,
                                             const std::vector<CovarianceComponent>& components,
                                             const Vec3& W_nT, const ReadingTerms& reading) {
  const Mat3 Ainv = calibration.A().inverse();
  const auto J = correction_jacobian(calibration, W_nT);
  std::array<Figure, 3> out;
  for (int c = 0; c < 3; ++c) {
    auto terms = project(J[c], components);
    // The reading's own terms are independent per sensor axis and reach B̂_c through A⁻¹.
    const Vec3 gain2 = Ainv.row(c).transpose().cwiseAbs2();
    terms.push_back({gain2.dot(reading.noise_var_nT2), reading.noise_dof, true, {}});
    if (reading.repeatability_var_nT2)
      terms.push_back({gain2.dot(*reading.repeatability_var_nT2), reading.repeatability_dof, true,
                       reading.repeatability_group});
    else
      terms.push_back({0.0, kInfiniteDof, false, {}});
    out[static_cast<std::size_t>(c)] = combine(terms);
  }
  return out;
}

}  // namespace hb::calib
