#pragma once
// The rows of a supply cage's coil-system calibration (schema version 8, docs/cage.md): the
// sweep's levels, the calibration's document and number, and what each run's result rests on.
#include <cstdint>
#include <optional>
#include <string>

#include "hb/db/records.hpp"

namespace hb::db {

// One level of the sweep: the supply swept (0, 1, 2 for x, y, z) and its set current, the
// means and standard deviations of the readback (MEAS:CURR?) and the reference over `samples`.
struct CoilPointRecord {
  int64_t run_id = 0;
  int idx = 0;
  int axis = 0;
  double set_A = 0.0;
  int64_t samples = 0;
  Vec3 current_A{}, current_sd_A{};
  Vec3 field_nT{}, field_sd_nT{};
};

struct CoilCalibrationRecord {
  int64_t run_id = 0;
  std::string number;  // as the run's certificate
  std::string station_id;
  std::string calibrated_at;  // ISO 8601 UTC, the run's end
  std::string due;            // ISO date
  std::string reference_certificate;
  std::string document_json;  // the `coil_system` object
};

struct RunTraceabilityRecord {
  int64_t run_id = 0;
  std::optional<std::string> coil_calibration;
  std::optional<std::string> reference_certificate;
};

struct TracedCertificate {
  std::string number;
  int64_t run_id = 0;
  std::string dut_serial;
  std::string recipe_name;
  std::string issued_at;
  std::string via;  // the standard it rests on directly: a coil calibration or the reference's
};

}  // namespace hb::db
