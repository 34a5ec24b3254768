#pragma once
// The coil-system calibration of a supply cage (`bench calibrate-coils`, docs/cage.md): each
// supply swept through both signs with the reference magnetometer read at every level, and K and
// B_ambient fitted by least squares. The result is what the configuration's `cage` object takes.
#include <cstddef>
#include <string>

#include "hb/app/configuration.hpp"
#include "hb/common/json_reader.hpp"

namespace hb::app {

struct CoilSweepOptions {
  double max_current_A = 1.0;  // each axis from −max to +max
  std::size_t levels = 21;     // per axis
  double settle_s = 0.5;
  std::size_t samples = 10;  // reference readings averaged per level
};

// Takes the bench lease of `db_path`, sweeps, fits, and leaves the supplies in the safe state.
// The configuration must name a supply cage and a reference magnetometer; the cage's own
// calibration, if any, is not used (the sweep sets currents, not fields). Returns
// {"cage": {"coil_matrix_nT_per_A", "ambient_nT"}, "sigma": {...}, "rms_residual_nT",
// "points", "reference": {identity}}. InputError for a configuration or options that cannot do
// it, instruments::InstrumentError from the instruments.
common::Json calibrate_coil_system(const Configuration& config, const std::string& db_path,
                                   const CoilSweepOptions& options);

}  // namespace hb::app
