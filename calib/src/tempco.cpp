#include "hb/calib/tempco.hpp"

#include <cmath>
#include <string>

#include "hb/calib/uncertainty.hpp"

namespace hb::calib {

namespace {

// y_k = a + c·(T_k − T_ref) by ordinary least squares, u(c) propagated from each plateau's own
// σ_k, its dof by Welch–Satterthwaite (each σ_k with its own dof), and χ². Not weighted by
// 1/σ_k²: a plateau's σ of B0 comes from its few zero-field sessions (3 dof for 4), and
// weights from so noisy a σ favour the plateaus whose σ came out low while 1/Σw understates
// the slope's uncertainty (a Monte-Carlo of the thermal recipe covered 85 % instead of 95 %).
// The plateaus of one recipe are alike, so equal weights lose little.
struct Line {
  double intercept = 0.0, slope = 0.0, slope_u = 0.0, slope_dof = kInfiniteDof, chi2 = 0.0;
};

Line ols_line(const std::vector<double>& x, const std::vector<double>& y,
              const std::vector<double>& u, const std::vector<double>& dof) {
  const auto n = static_cast<double>(x.size());
  double xm = 0, ym = 0;
  for (std::size_t k = 0; k < x.size(); ++k) xm += x[k] / n, ym += y[k] / n;
  double sxx = 0, sxy = 0;
  for (std::size_t k = 0; k < x.size(); ++k) {
    sxx += (x[k] - xm) * (x[k] - xm);
    sxy += (x[k] - xm) * (y[k] - ym);
  }
  Line l;
  l.slope = sxy / sxx;
  l.intercept = ym - l.slope * xm;
  double var = 0.0, denominator = 0.0;
  for (std::size_t k = 0; k < x.size(); ++k) {
    // c = Σ α_k y_k with α_k = (x_k − x̄) / Sxx.
    const double term = std::pow((x[k] - xm) / sxx * u[k], 2);
    var += term;
    if (std::isfinite(dof[k])) denominator += term * term / dof[k];
    const double r = (y[k] - l.intercept - l.slope * x[k]) / std::max(u[k], 1e-15);
    l.chi2 += r * r;
  }
  l.slope_u = std::sqrt(var);
  l.slope_dof = denominator > 0.0 ? var * var / denominator : kInfiniteDof;
  return l;
}

}  // namespace

Calibration TempcoFit::at(double T_C) const {
  const double dT = T_C - T_ref_C;
  Mat3 A = at_ref.A();
  for (int i = 0; i < 3; ++i) A.row(i) *= 1.0 + scale_ppm_per_C(i) * 1e-6 * dT;
  const Vec3 B0 = at_ref.B0_nT() + offset_nT_per_C * dT;
  if (at_ref.b_ij_nT()) return Calibration::from_b_ij(at_ref.model(), B0, *at_ref.b_ij_nT(), A);
  return Calibration(at_ref.model(), B0, at_ref.b_nT(), A);
}

TempcoFit fit_tempco(const std::vector<PlateauCalibration>& plateaus, double T_ref_C) {
  if (plateaus.size() < 2)
    throw CalibError("tempco: needs at least 2 plateaus, got " + std::to_string(plateaus.size()));
  const Model model = plateaus.front().calibration.model();
  TempcoFit f;
  f.T_ref_C = T_ref_C;
  f.plateaus = static_cast<int>(plateaus.size());
  f.min_C = f.max_C = plateaus.front().temperature_C;
  std::vector<double> x;
  for (const auto& p : plateaus) {
    if (p.calibration.model() != model)
      throw CalibError("tempco: the plateaus were fitted with different models");
    x.push_back(p.temperature_C - T_ref_C);
    f.min_C = std::min(f.min_C, p.temperature_C);
    f.max_C = std::max(f.max_C, p.temperature_C);
  }
  if (f.max_C - f.min_C <= 0.0)
    throw CalibError("tempco: the plateaus' temperatures do not differ");
  Vec3 B0_ref, scale_ref;
  for (int i = 0; i < 3; ++i) {
    std::vector<double> y, u, dof;
    for (const auto& p : plateaus) {
      y.push_back(p.calibration.B0_nT()(i));
      u.push_back(p.B0_u_nT(i));
      dof.push_back(p.B0_dof(i));
    }
    const Line o = ols_line(x, y, u, dof);
    f.offset_nT_per_C(i) = o.slope;
    f.offset_u(i) = o.slope_u;
    f.offset_dof(i) = o.slope_dof;
    f.offset_chi2(i) = o.chi2;
    B0_ref(i) = o.intercept;
    y.clear(), u.clear(), dof.clear();
    for (const auto& p : plateaus) {
      y.push_back(p.calibration.A()(i, i));
      u.push_back(p.scale_u(i));
      dof.push_back(p.scale_dof(i));
    }
    const Line s = ols_line(x, y, u, dof);
    scale_ref(i) = s.intercept;
    // Relative to the scale at T_ref; that intercept's own uncertainty is a part in 1e5 of a
    // slope's, far below its.
    f.scale_ppm_per_C(i) = s.slope / s.intercept * 1e6;
    f.scale_u_ppm(i) = s.slope_u / std::abs(s.intercept) * 1e6;
    f.scale_dof(i) = s.slope_dof;
    f.scale_chi2(i) = s.chi2;
  }
  for (int i = 0; i < 3; ++i) {
    f.offset_U(i) = coverage_factor(std::max(1.0, f.offset_dof(i))) * f.offset_u(i);
    f.scale_U_ppm(i) = coverage_factor(std::max(1.0, f.scale_dof(i))) * f.scale_u_ppm(i);
  }
  // Each plateau's A brought to T_ref row by row, then averaged: the rows' directions and b
  // do not move with temperature in this model.
  Mat3 A = Mat3::Zero(), b_ij = Mat3::Zero();
  Vec3 b = Vec3::Zero();
  bool per_axis = true;
  for (const auto& p : plateaus) {
    Mat3 Ak = p.calibration.A();
    const double dT = p.temperature_C - T_ref_C;
    for (int i = 0; i < 3; ++i) Ak.row(i) /= 1.0 + f.scale_ppm_per_C(i) * 1e-6 * dT;
    A += Ak / static_cast<double>(plateaus.size());
    b += p.calibration.b_nT() / static_cast<double>(plateaus.size());
    if (p.calibration.b_ij_nT())
      b_ij += *p.calibration.b_ij_nT() / static_cast<double>(plateaus.size());
    else
      per_axis = false;
  }
  for (int i = 0; i < 3; ++i) A.row(i) *= scale_ref(i) / A(i, i);
  f.at_ref =
      per_axis ? Calibration::from_b_ij(model, B0_ref, b_ij, A) : Calibration(model, B0_ref, b, A);
  return f;
}

TempcoPrediction predict_tempco(const std::vector<double>& plateaus_C,
                                const PlateauCalibration& typical) {
  std::vector<PlateauCalibration> plateaus;
  for (const double t : plateaus_C) {
    PlateauCalibration p = typical;
    p.temperature_C = t;
    plateaus.push_back(p);
  }
  const TempcoFit f = fit_tempco(plateaus);
  return {f.offset_U, f.scale_U_ppm};
}

}  // namespace hb::calib
