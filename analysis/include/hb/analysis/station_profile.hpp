#pragma once
// The station: the laboratory and the bench a calibration is made on, the reference standard
// the coil system is traced to, and the Type-B terms of its uncertainty budget. The `station`
// object of the configuration file (docs/configuration.md).
#include <map>
#include <optional>
#include <string>
#include <vector>

#include "hb/analysis/control_chart.hpp"
#include "hb/common/json_reader.hpp"

namespace hb::analysis {

// Type-B standard uncertainties (k = 1) of the reference standard, and the sensor's power-up
// repeatability to assume when a run cannot measure it (a single zero-field session).
struct UncertaintyTerms {
  double coil_constant_rel = 0.0;          // relative, of the field each axis makes
  double orthogonality_deg = 0.0;          // of the coil axes' angles
  double residual_field_nT = 0.0;          // of the field left at a zero setpoint, per axis
  double reference_magnetometer_nT = 0.0;  // of the controller's readback, per axis
  std::optional<double> sensor_repeatability_nT;
  double mounting_alignment_deg = 0.0;  // of the sensor's mounting to the coil frame, per axis
  double homogeneity_rel = 0.0;  // of the field over the sensor's volume and position, relative
  double coil_drift_rel_per_year = 0.0;  // the coil constant's drift bound, relative per year
  // Years from the reference's calibration to the run: set when the run starts, not in the file.
  double reference_age_years = 0.0;
  // The sensor's temperature coefficients until it has a thermal calibration, and how far from
  // the calibration's temperature its readings may be taken (a bound, ± °C).
  double temperature_scale_ppm_per_C = 0.0;
  double temperature_offset_nT_per_C = 0.0;
  double temperature_range_C = 0.0;
  bool operator==(const UncertaintyTerms&) const = default;
};

struct StationProfile;
// Years from the reference's calibration date to `date_iso` (YYYY-MM-DD, anything after it
// ignored): how long the coil constant has had to drift. 0 when either date is missing or not
// a date, or the reference was calibrated later.
double reference_age_years(const StationProfile& station, const std::string& date_iso);

struct StationProfile {
  // A stable name of this bench ("cage-2") for the fleet's central store; when empty, one is
  // generated once and kept in the bench's database.
  std::string id;
  std::string name;  // for people: "Cage 2, building C"

  struct Lab {
    std::string name, address, accreditation_id;
    bool operator==(const Lab&) const = default;
  } lab;

  // The coil system and its controller's reference magnetometer: what every field it makes is
  // traced to.
  struct Reference {
    std::string description;
    std::string certificate;  // the number of its own calibration certificate
    std::string calibrated;   // ISO date of that calibration
    std::string due;          // ISO date its calibration is due
    bool operator==(const Reference&) const = default;
  } reference;

  // The supply cage's reference magnetometer (docs/cage.md), traced by a certificate of its
  // own: absent for a bench whose field is traced through its coil controller alone.
  struct ReferenceMagnetometer {
    std::string certificate;  // its number
    double U_nT = 0.0;        // expanded uncertainty per axis, as the certificate states it
    std::string due;          // ISO date its calibration is due
    bool operator==(const ReferenceMagnetometer&) const = default;
  };
  std::optional<ReferenceMagnetometer> reference_magnetometer;

  UncertaintyTerms uncertainty;

  // When set, certificates recommend a recalibration this many days after the calibration
  // date. None by default: a lab states a recalibration date only where its customer agreed
  // to one (ISO/IEC 17025, 7.8.4.3).
  std::optional<int> recalibration_interval_days;
  // The lab's quality system (docs/quality.md). `approval`: a completed calibration's
  // certificate is a draft until a named approver issues it. `check_standards`: the serials of
  // the lab's check sensors, whose runs feed control charts and gate the calibrations of other
  // serials; `check_interval_days`: how long a check standard may go unrun before a warning.
  // `recalibration_from_history`: the recommended recalibration date follows the interval
  // the serial's own history supports (bench interval), where it has enough of one.
  bool approval_required = false;
  std::vector<std::string> check_standards;
  std::optional<int> check_interval_days;
  bool recalibration_from_history = false;
  // The chart rules that close the gate (`gate_rules`), rule 1 alone by default. Every rule
  // still shows on the charts; each one more in the gate adds its own false alarms, over every
  // parameter charted (docs/quality.md, "False alarms").
  std::vector<std::string> gate_rules{"1"};
  // Frozen control limits the lab states, by check standard's serial and parameter
  // (`control_limits: {SN: {B0_x_nT: {center, sigma}}}`), instead of the first runs'.
  std::map<std::string, std::map<std::string, ChartLimits>> control_limits;
  // Sync each finished run to the fleet's central store (a postgresql:// URI).
  std::optional<std::string> sync_to;
  // The recipe (its file stem) the operator station's picker opens on; without it, the first
  // calibration recipe of the folder.
  std::optional<std::string> default_recipe;
  // The number of the supply cage's coil-system calibration (docs/cage.md) a run on this bench
  // sets its fields through and traces them to.
  std::optional<std::string> coil_calibration;

  bool operator==(const StationProfile&) const = default;
};

// The `station` object; JsonError naming the key.
StationProfile station_from_json(const common::JsonReader& j);
common::Json to_json(const StationProfile& s);

}  // namespace hb::analysis
