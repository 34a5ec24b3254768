#pragma once
// The certificate of a supply cage's coil-system calibration (docs/cage.md): what the run
// measured and its number, rendered as PDF, JSON and Markdown. Built from the stored run and
// its coil calibration, nothing else.
#include <string>

#include "hb/analysis/station_profile.hpp"
#include "hb/common/json_reader.hpp"
#include "hb/db/coil_records.hpp"

namespace hb::report {

struct CoilSystemCertificate {
  db::RunRecord run;  // the cage as coil_*, the reference magnetometer as mag_*
  db::CoilCalibrationRecord calibration;
  analysis::StationProfile station;  // as the run stored it
  common::Json document;             // the `coil_system` object, `number` included
  bool simulated = false;
};

// InputError-free: a stored document that does not parse is a std::runtime_error.
CoilSystemCertificate coil_system_certificate(const db::RunRecord& run,
                                              const db::CoilCalibrationRecord& calibration);

std::string render_coil_system_pdf(const CoilSystemCertificate& c);
// {"report": "coil-system", "run": {...}, "coil_system": {...}}
std::string render_coil_system_json(const CoilSystemCertificate& c);
std::string render_coil_system_md(const CoilSystemCertificate& c);

}  // namespace hb::report
