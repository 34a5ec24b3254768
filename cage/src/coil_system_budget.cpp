#include "hb/cage/coil_system_budget.hpp"

#include <Eigen/Dense>
#include <algorithm>
#include <cmath>

namespace hb::cage {

namespace {

constexpr double kDegPerRad = 57.29577951308232;

// Each row of the model shares the design (I_x, I_y, I_z, 1): the diagonal of (XᵀX)⁻¹ turns
// a variance of one point's mean field into the variance of each coefficient.
Eigen::Vector4d design_diagonal(const std::vector<CoilSystemPoint>& points) {
  Eigen::Matrix4d xtx = Eigen::Matrix4d::Zero();
  for (const auto& p : points) {
    const Eigen::Vector4d x(p.current_A[0], p.current_A[1], p.current_A[2], 1.0);
    xtx += x * x.transpose();
  }
  return xtx.inverse().diagonal();
}

// A variance per field axis (of one point's mean) propagated into every coefficient.
CoilBudgetTerm propagated(std::string name, const Vec3& variance, const Eigen::Vector4d& d) {
  CoilBudgetTerm t{std::move(name), 'A', {}, {}};
  for (std::size_t i = 0; i < 3; ++i) {
    for (std::size_t j = 0; j < 3; ++j)
      t.matrix_nT_per_A[i][j] = std::sqrt(variance[i] * d(static_cast<Eigen::Index>(j)));
    t.ambient_nT[i] = std::sqrt(variance[i] * d(3));
  }
  return t;
}

Vec3 non_orthogonality_deg(const Mat3& k) {
  auto column = [&](std::size_t j) { return Eigen::Vector3d(k[0][j], k[1][j], k[2][j]); };
  constexpr std::size_t pairs[3][2] = {{1, 2}, {2, 0}, {0, 1}};
  Vec3 out{};
  for (std::size_t p = 0; p < 3; ++p) {
    const auto a = column(pairs[p][0]), b = column(pairs[p][1]);
    const double c = std::clamp(a.dot(b) / (a.norm() * b.norm()), -1.0, 1.0);
    out[p] = 90.0 - std::acos(c) * kDegPerRad;
  }
  return out;
}

}  // namespace

CoilSystemEvaluation evaluate_coil_system(const std::vector<CoilSystemPoint>& points,
                                          const CoilBudgetInputs& inputs) {
  CoilSystemEvaluation e;
  e.fit = fit_coil_system(points);
  const Mat3& k = e.fit.calibration.coil_matrix_nT_per_A;
  const Vec3& a = e.fit.calibration.ambient_nT;
  const Eigen::Vector4d d = design_diagonal(points);
  const double n_points = static_cast<double>(points.size());

  // Pooled within-level variances of one reading, then of a level's mean.
  Vec3 reference_var{}, current_var{};
  for (const auto& p : points)
    for (std::size_t i = 0; i < 3; ++i) {
      const double n = static_cast<double>(std::max<std::size_t>(p.samples, 1));
      reference_var[i] += p.field_sd_nT[i] * p.field_sd_nT[i] / n / n_points;
      current_var[i] += p.current_sd_A[i] * p.current_sd_A[i] / n / n_points;
    }
  // The readback's scatter, as the field it stands for on each axis: Σ_j K_ij² σ²(I_j).
  Vec3 readback_var{}, lack_of_fit_var{};
  for (std::size_t i = 0; i < 3; ++i)
    for (std::size_t j = 0; j < 3; ++j) readback_var[i] += k[i][j] * k[i][j] * current_var[j];
  // Whatever the residuals hold beyond that scatter is the straight line's own shortfall.
  for (std::size_t i = 0; i < 3; ++i) {
    const double rss = e.fit.rms_residual_nT[i] * e.fit.rms_residual_nT[i] * n_points;
    const double residual_var = rss / (n_points - 4.0);
    lack_of_fit_var[i] = std::max(0.0, residual_var - reference_var[i] - readback_var[i]);
  }

  // The reference's certificate: an error of a reading that is bounded by U at every field,
  // taken as an offset (all of it in B_ambient) and a scale error that reaches it at the
  // largest field the sweep made on that axis (K and B_ambient scale with it).
  const double u_ref = inputs.reference_U_nT / 2.0;
  CoilBudgetTerm reference{"reference magnetometer (certificate)", 'B', {}, {}};
  for (std::size_t i = 0; i < 3; ++i) {
    double full = 0.0;
    for (const auto& p : points) full = std::max(full, std::abs(p.field_nT[i]));
    const double scale = full > 0.0 ? u_ref / full : 0.0;
    for (std::size_t j = 0; j < 3; ++j) reference.matrix_nT_per_A[i][j] = scale * std::abs(k[i][j]);
    reference.ambient_nT[i] = std::hypot(u_ref, scale * a[i]);
  }
  // A gain error of supply j's readback scales column j of K the other way; B_ambient, at
  // zero current, does not see it.
  CoilBudgetTerm gain{"current readback (gain)", 'B', {}, {}};
  for (std::size_t i = 0; i < 3; ++i)
    for (std::size_t j = 0; j < 3; ++j)
      gain.matrix_nT_per_A[i][j] = inputs.current_readback_rel * std::abs(k[i][j]);

  e.terms = {reference, propagated("reference magnetometer (noise)", reference_var, d), gain,
             propagated("current readback (noise)", readback_var, d),
             propagated("fit (lack of fit)", lack_of_fit_var, d)};
  for (const auto& t : e.terms)
    for (std::size_t i = 0; i < 3; ++i) {
      for (std::size_t j = 0; j < 3; ++j)
        e.matrix_u_nT_per_A[i][j] += t.matrix_nT_per_A[i][j] * t.matrix_nT_per_A[i][j];
      e.ambient_u_nT[i] += t.ambient_nT[i] * t.ambient_nT[i];
    }
  for (std::size_t i = 0; i < 3; ++i) {
    for (std::size_t j = 0; j < 3; ++j) {
      e.matrix_u_nT_per_A[i][j] = std::sqrt(e.matrix_u_nT_per_A[i][j]);
      e.matrix_U_nT_per_A[i][j] = e.coverage_factor * e.matrix_u_nT_per_A[i][j];
    }
    e.ambient_u_nT[i] = std::sqrt(e.ambient_u_nT[i]);
    e.ambient_U_nT[i] = e.coverage_factor * e.ambient_u_nT[i];
  }

  // Linearity: each axis's residuals against what its own coil makes at the largest current.
  double max_current = 0.0;
  for (const auto& p : points)
    for (double c : p.current_A) max_current = std::max(max_current, std::abs(c));
  for (const auto& p : points)
    for (std::size_t i = 0; i < 3; ++i) {
      double model = a[i];
      for (std::size_t j = 0; j < 3; ++j) model += k[i][j] * p.current_A[j];
      e.max_residual_nT[i] = std::max(e.max_residual_nT[i], std::abs(p.field_nT[i] - model));
    }
  for (std::size_t i = 0; i < 3; ++i) {
    e.full_scale_nT[i] = std::abs(k[i][i]) * max_current;
    e.linearity_ppm[i] =
        e.full_scale_nT[i] > 0.0 ? 1e6 * e.max_residual_nT[i] / e.full_scale_nT[i] : 0.0;
  }

  // The angles and their uncertainty by first-order propagation of every element's own (the
  // elements taken as independent: the reference's scale term moves a column's entries
  // together, which leaves the angles nearly unchanged).
  e.non_orthogonality_deg = non_orthogonality_deg(k);
  Vec3 var{};
  for (std::size_t i = 0; i < 3; ++i)
    for (std::size_t j = 0; j < 3; ++j) {
      const double h = e.matrix_u_nT_per_A[i][j];
      if (!(h > 0.0)) continue;
      Mat3 kp = k;
      kp[i][j] += h;
      const Vec3 moved = non_orthogonality_deg(kp);
      for (std::size_t p = 0; p < 3; ++p)
        var[p] += (moved[p] - e.non_orthogonality_deg[p]) * (moved[p] - e.non_orthogonality_deg[p]);
    }
  for (std::size_t p = 0; p < 3; ++p)
    e.non_orthogonality_U_deg[p] = e.coverage_factor * std::sqrt(var[p]);

  // The terms of a DUT's budget: a field set through K⁻¹ is off by δK·K⁻¹B, so axis j's field
  // scales by u(K_jj)/K_jj and tilts towards axis i by u(K_ij)/K_jj.
  for (std::size_t j = 0; j < 3; ++j) {
    const double kjj = std::abs(k[j][j]);
    e.coil_constant_rel = std::max(e.coil_constant_rel, e.matrix_u_nT_per_A[j][j] / kjj);
    for (std::size_t i = 0; i < 3; ++i)
      if (i != j)
        e.orthogonality_deg =
            std::max(e.orthogonality_deg, e.matrix_u_nT_per_A[i][j] / kjj * kDegPerRad);
    e.residual_field_nT = std::max(e.residual_field_nT, e.ambient_u_nT[j]);
  }
  return e;
}

namespace {

common::Json matrix_json(const Mat3& m) {
  common::Json out = common::Json::array();
  for (const auto& row : m) out.push_back({row[0], row[1], row[2]});
  return out;
}

common::Json vector_json(const Vec3& v) { return {v[0], v[1], v[2]}; }

}  // namespace

common::Json to_json(const CoilSystemEvaluation& e) {
  common::Json budget = common::Json::array();
  for (const auto& t : e.terms)
    budget.push_back({{"term", t.name},
                      {"type", std::string(1, t.type)},
                      {"matrix_nT_per_A", matrix_json(t.matrix_nT_per_A)},
                      {"ambient_nT", vector_json(t.ambient_nT)}});
  return {{"matrix_nT_per_A", matrix_json(e.fit.calibration.coil_matrix_nT_per_A)},
          {"ambient_nT", vector_json(e.fit.calibration.ambient_nT)},
          {"expanded_uncertainties",
           {{"coverage_factor", e.coverage_factor},
            {"matrix_nT_per_A", matrix_json(e.matrix_U_nT_per_A)},
            {"ambient_nT", vector_json(e.ambient_U_nT)}}},
          {"budget", budget},
          {"linearity",
           {{"max_residual_nT", vector_json(e.max_residual_nT)},
            {"full_scale_nT", vector_json(e.full_scale_nT)},
            {"residual_ppm_of_full_scale", vector_json(e.linearity_ppm)},
            {"rms_residual_nT", vector_json(e.fit.rms_residual_nT)}}},
          {"orthogonality",
           {{"pairs", {"yz", "zx", "xy"}},
            {"non_orthogonality_deg", vector_json(e.non_orthogonality_deg)},
            {"expanded_uncertainty_deg", vector_json(e.non_orthogonality_U_deg)}}},
          {"dut_terms",
           {{"coil_constant_rel", e.coil_constant_rel},
            {"orthogonality_deg", e.orthogonality_deg},
            {"residual_field_nT", e.residual_field_nT}}},
          {"points", e.fit.points}};
}

}  // namespace hb::cage
