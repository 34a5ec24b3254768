#pragma once
// What a coil-system calibration states besides K and B_ambient (docs/cage.md): the GUM
// uncertainty budget of every element, the linearity of each axis and the angles between the
// coils' field directions, and the standard uncertainties a DUT run on the calibrated cage
// takes for its coil terms. Pure: the sweep's points in, the figures out.
#include <string>
#include <vector>

#include "hb/cage/coil_system_fit.hpp"
#include "hb/common/json_reader.hpp"

namespace hb::cage {

struct CoilBudgetInputs {
  // The reference magnetometer's certificate: expanded uncertainty (k = 2) of a reading, per
  // axis, at any field of its range.
  double reference_U_nT = 0.0;
  // Standard uncertainty of the supplies' current readback (MEAS:CURR?) as a gain, relative:
  // the supply's datasheet accuracy over √3 for a rectangular bound.
  double current_readback_rel = 0.0;
};

// One line of the budget: the standard uncertainty (k = 1) it gives every element.
struct CoilBudgetTerm {
  std::string name;
  char type = 'A';  // 'A' from the sweep's own scatter, 'B' from a stated figure
  Mat3 matrix_nT_per_A{};
  Vec3 ambient_nT{};
};

struct CoilSystemEvaluation {
  CoilSystemFit fit;
  std::vector<CoilBudgetTerm> terms;
  double coverage_factor = 2.0;
  Mat3 matrix_u_nT_per_A{};  // combined standard uncertainties
  Vec3 ambient_u_nT{};
  Mat3 matrix_U_nT_per_A{};  // expanded, k = coverage_factor
  Vec3 ambient_U_nT{};
  // Per field axis: the largest |residual| of the straight-line model, the field the axis's own
  // coil makes at the sweep's largest current, and their ratio in ppm.
  Vec3 max_residual_nT{};
  Vec3 full_scale_nT{};
  Vec3 linearity_ppm{};
  // 90° minus the angle between the field directions of the coil pairs (y,z), (z,x), (x,y)
  // (the columns of K), and their expanded uncertainties.
  Vec3 non_orthogonality_deg{};
  Vec3 non_orthogonality_U_deg{};
  // What a DUT run through this calibration takes for its coil terms (standard, k = 1): the
  // largest relative uncertainty of a diagonal element; the largest tilt of a field axis the
  // off-diagonal uncertainties leave, u(K_ij)/|K_jj|, in degrees; the largest of the ambient's.
  double coil_constant_rel = 0.0;
  double orthogonality_deg = 0.0;
  double residual_field_nT = 0.0;
};

// std::invalid_argument as fit_coil_system.
CoilSystemEvaluation evaluate_coil_system(const std::vector<CoilSystemPoint>& points,
                                          const CoilBudgetInputs& inputs);

// The `coil_system` document (docs/cage.md#the-coil-system-calibration): matrix_nT_per_A,
// ambient_nT, expanded_uncertainties, budget, linearity, orthogonality, dut_terms, points.
common::Json to_json(const CoilSystemEvaluation& e);

}  // namespace hb::cage
