#pragma once
// The temperature model of docs/calibration.md "Temperature": the offset B0 and the scale of
// each row of A linear in the sensor's temperature about T_ref, fitted to the calibrations of
// a run's plateaus; b and the directions of A's rows (the angles) are held at their means.
// Pure: data in, parameters out.
#include <optional>
#include <vector>

#include "hb/calib/calibration.hpp"
#include "hb/calib/types.hpp"
#include "hb/calib/uncertainty.hpp"

namespace hb::calib {

// What one plateau's own calibration gives, with its Type-A standard uncertainties and their
// dof (the budget of a fit with no station terms: those are the same at every plateau and
// do not move a slope).
struct PlateauCalibration {
  double temperature_C = 0.0;  // the sensor's, over the plateau's dwells
  Calibration calibration{Model::paper, Vec3::Zero(), Vec3::Zero(), Mat3::Identity()};
  Vec3 B0_u_nT = Vec3::Zero();
  Vec3 B0_dof = Vec3::Constant(kInfiniteDof);
  Vec3 scale_u = Vec3::Zero();  // of A_ii, the scale of row i
  Vec3 scale_dof = Vec3::Constant(kInfiniteDof);
};

// The reference temperature unless a caller names one: ISO 1's 20 °C.
inline constexpr double kDefaultTRef_C = 20.0;

struct TempcoFit {
  double T_ref_C = kDefaultTRef_C;
  double min_C = 0.0, max_C = 0.0;  // the plateaus' temperatures: where the model holds
  int plateaus = 0;
  Vec3 offset_nT_per_C = Vec3::Zero();  // dB0_i/dT
  Vec3 scale_ppm_per_C = Vec3::Zero();  // (dA_ii/dT) / A_ii(T_ref), ×1e6
  // Standard uncertainties, their effective dof (Welch–Satterthwaite over the plateaus),
  // and the expanded uncertainties at 95 % (k from Student's t at that dof).
  Vec3 offset_u = Vec3::Zero(), offset_dof = Vec3::Zero(), offset_U = Vec3::Zero();
  Vec3 scale_u_ppm = Vec3::Zero(), scale_dof = Vec3::Zero(), scale_U_ppm = Vec3::Zero();
  // χ² of each line about the plateaus with plateaus − 2 dof: a curve the line misses shows.
  Vec3 offset_chi2 = Vec3::Zero(), scale_chi2 = Vec3::Zero();
  // The calibration at T_ref: B0 and each row's scale from the lines, b and each row's
  // direction the plateaus' means.
  Calibration at_ref{Model::paper, Vec3::Zero(), Vec3::Zero(), Mat3::Identity()};

  // The calibration at the sensor's temperature T (also outside min_C..max_C: the caller
  // says whether that is allowed): B0 + o·(T − T_ref), row i of A × (1 + s_i·1e-6·(T − T_ref)).
  Calibration at(double T_C) const;
  bool in_range(double T_C) const { return T_C >= min_C && T_C <= max_C; }
};

// Least squares of each offset and each scale on temperature, with the slope's uncertainty
// from the plateaus' own (tempco.cpp says why they are not weights). Throws CalibError for fewer
// than 2 plateaus at distinct temperatures, or plateaus of different models.
TempcoFit fit_tempco(const std::vector<PlateauCalibration>& plateaus,
                     double T_ref_C = kDefaultTRef_C);

// What a thermal design should give, before it runs: the expanded uncertainties of the
// slopes when every plateau at `plateaus_C` is calibrated as well as `typical` (a plateau's
// predicted Type-A figures): fit_tempco on plateaus lying exactly on a line.
struct TempcoPrediction {
  Vec3 offset_U_nT_per_C = Vec3::Zero();
  Vec3 scale_U_ppm_per_C = Vec3::Zero();
};
TempcoPrediction predict_tempco(const std::vector<double>& plateaus_C,
                                const PlateauCalibration& typical);

}  // namespace hb::calib
