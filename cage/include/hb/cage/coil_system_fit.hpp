#pragma once
// The coil system's calibration measured with the reference magnetometer (docs/cage.md): each
// supply's current swept through both signs while the others stay at 0 A, the reference read at
// every level, and K (9) and B_ambient (3) fitted by least squares to B = K·I + B_ambient.
// Row i of the model is a linear regression of B_i on (I_x, I_y, I_z, 1), so the rows are fitted
// independently, each with its own residual.
#include <cstddef>
#include <vector>

#include "hb/cage/supply_cage.hpp"
#include "hb/instruments/reference_magnetometer.hpp"

namespace hb::cage {

// One level of a sweep: the currents measured (MEAS:CURR?) and the reference's mean reading,
// with the readings' standard deviations within the level (what the budget's noise terms are
// estimated from) and which supply was swept to what current.
struct CoilSystemPoint {
  Vec3 current_A{};
  Vec3 field_nT{};
  Vec3 current_sd_A{};
  Vec3 field_sd_nT{};
  std::size_t samples = 1;
  std::size_t axis = 0;
  double set_A = 0.0;
};

struct CoilSystemFit {
  CageCalibration calibration;
  Mat3 coil_matrix_sigma_nT_per_A{};  // standard uncertainty of each K_ij from the residuals
  Vec3 ambient_sigma_nT{};
  Vec3 rms_residual_nT{};  // per field axis
  std::size_t points = 0;
};

// std::invalid_argument when the points cannot determine the 12 parameters (fewer than 5, or
// currents that do not span all three axes and a constant).
CoilSystemFit fit_coil_system(const std::vector<CoilSystemPoint>& points);

struct CoilSystemSweep {
  double max_current_A = 1.0;  // each axis from −max to +max
  std::size_t levels = 21;     // per axis, evenly spaced, ≥ 21 so a line is well determined
  double settle_s = 0.5;       // after each level is reached, before reading
  std::size_t samples = 10;    // reference readings averaged per level
};

// Sweeps each axis of `cage` in turn (slew-limited, the others at 0 A) with its output on, reads
// `reference` at every level, and ends in the safe state whatever happens. InstrumentError from
// the instruments; std::invalid_argument for a sweep beyond the cage's current limit or with
// fewer than 2 levels or samples.
std::vector<CoilSystemPoint> sweep_coil_system(SupplyCage& cage,
                                               instruments::ReferenceMagnetometer& reference,
                                               instruments::Clock& clock,
                                               const CoilSystemSweep& sweep);

}  // namespace hb::cage
