#pragma once
// The rows of the run store as plain structs, one to one with its tables, so what the bench
// writes is what a plain `sqlite3` query reads (docs/storage.md).
//
// Times are ISO 8601 UTC text supplied by the caller (the store never reads a clock).
// Status, kind and role are the lower-case words of the schema's CHECK constraints. SQLite
// cannot store NaN: a NaN reading is stored as NULL and read back as NaN.
#include <array>
#include <cstdint>
#include <optional>
#include <stdexcept>
#include <string>
#include <string_view>
#include <vector>

#include "hb/common/run_words.hpp"

namespace hb::db {

using common::EventKind;
using common::RunStatus;
using common::StepStatus;

using Vec3 = std::array<double, 3>;

// The one error kind of db/: which store operation failed and SQLite's (or our) reason.
class DbError : public std::runtime_error {
 public:
  // `code` is SQLite's extended result code, or 0 when the store itself refused.
  DbError(std::string operation, std::string detail, int code = 0);
  const std::string& operation() const { return operation_; }
  const std::string& detail() const { return detail_; }
  int code() const { return code_; }
  // SQLite found no room on the disk (SQLITE_FULL): what was committed before is intact.
  bool disk_full() const { return (code_ & 0xff) == 13; }
  // Reading or writing the file or its -wal and -shm companions failed (SQLITE_IOERR): on a
  // full disk, the -shm file that cannot be made.
  bool io_error() const { return (code_ & 0xff) == 10; }

 private:
  std::string operation_;
  std::string detail_;
  int code_;
};

// The words the store holds, read back: DbError for a word this version does not know.
RunStatus run_status_of(std::string_view word);
EventKind event_kind_of(std::string_view word);
StepStatus step_status_of(std::string_view word);

struct RunRecord {
  int64_t id = 0;  // assigned by create_run
  std::string uuid;
  std::string recipe_name;
  std::string recipe_text;
  std::string recipe_sha256;
  std::string config_json;
  std::string coil_model;
  std::string coil_serial;
  std::string coil_firmware;
  std::string mag_model;
  std::string mag_serial;
  std::string mag_firmware;
  std::string dut_serial;
  std::string operator_name;  // column `operator`
  std::string software_version;
  // Stored as the signed 64-bit integer with the same bits: SQLite integers are signed.
  std::optional<uint64_t> seed;
  std::string started_at;
  std::optional<std::string> ended_at;
  RunStatus status = RunStatus::running;
  std::optional<std::string> reason;
  std::optional<int64_t> owner_pid;  // the process that ran it last (for messages)
  // Unused by this code: liveness is the run's lease (lease.hpp), not a time.
  std::optional<std::string> lease_until;
  std::string purpose = "calibration";  // calibration | check
  std::string customer;                 // whom the calibration is for; may be empty
  // The bench the run was recorded on: not a column of `runs` but the station id of the store
  // that holds it (a bench's own database) or the one it was synced from (the central store),
  // so a report can name the bench either way.
  std::string station;
};

struct StepRecord {
  int64_t id = 0;              // assigned by insert_planned_steps
  int64_t run_id = 0;          // assigned by insert_planned_steps
  int idx = 0;                 // position in the plan, from 0
  std::string kind = "dwell";  // dwell | power_cycle | prompt | wait
  std::string role = "none";   // none | zero_field | fit | check | validation
  std::string label;
  std::string source;
  Vec3 field_nT{};
  double settle_s = 0.0;
  int64_t samples_planned = 0;
  double tolerance_nT = 0.0;
  std::optional<int64_t> session;
  // The power session the step ran in (schema version 3; none in the rows of an older file).
  std::optional<int64_t> power_session;
  std::optional<double> limit_per_axis_nT;
  std::optional<Vec3> readback_start_nT;
  std::optional<Vec3> readback_end_nT;
  StepStatus status = StepStatus::pending;
  std::optional<std::string> started_at;
  std::optional<std::string> ended_at;
  int64_t n_valid = 0;  // counted from the stored samples when the step ends
  int64_t n_invalid = 0;
};

// The temperature of a dwell of a thermal run (schema version 8).
struct StepTemperatureRecord {
  int idx = 0;  // the step's position in the plan
  int plateau = 0;
  double plateau_C = 0.0;  // the plateau's setpoint
  double air_C = 0.0;      // the chamber's air over the dwell
  double dut_C = 0.0;      // its DUT probe over the dwell
};

struct SampleRecord {
  int64_t seq = 0;  // order within the step
  double t_s = 0.0;
  Vec3 field_nT{};
  std::array<int32_t, 3> raw{};
  bool valid = true;
};

struct EventRecord {
  int64_t id = 0;
  int64_t run_id = 0;
  std::string at;
  EventKind kind = EventKind::warning;
  std::string message;
  // What the event records as a number: the ambient temperature in °C of an `environment`
  // event (schema version 5); none for every other event.
  std::optional<double> value;
};

struct FitRecord {
  int64_t id = 0;  // assigned by add_fit
  int64_t run_id = 0;
  std::string model;
  std::string created_at;
  std::string software_version;
  std::string parameters_json;  // the full fit result, as the caller serialised it
  Vec3 B0_nT{};
  std::optional<Vec3> b_nT;  // absent for models without the b term
  std::optional<double> cond_A;
};

// What a run's analysis is told when the run starts (schema version 5): the models to fit, the
// first the recipe's, the estimator and the station's Type-B standard uncertainties, as the
// calibration library names them.
struct AnalysisInputsRecord {
  int64_t run_id = 0;
  std::vector<std::string> models;  // stored comma-separated: "paper,paper-no-b,affine"
  std::string estimator;            // "session-referenced" | "paper"
  double coil_constant_rel = 0.0;
  double orthogonality_deg = 0.0;
  double residual_field_nT = 0.0;
  double reference_magnetometer_nT = 0.0;
  std::optional<double> sensor_repeatability_nT;
  std::string decision_rule = "guarded";  // "guarded" | "simple" | "non-binary"
  // Schema version 7: the terms a lab states besides the coils' own.
  double mounting_alignment_deg = 0.0;
  double homogeneity_rel = 0.0;
  double coil_drift_rel_per_year = 0.0;
  double reference_age_years = 0.0;
  double temperature_scale_ppm_per_C = 0.0;
  double temperature_offset_nT_per_C = 0.0;
  double temperature_range_C = 0.0;
};

// Certificates of runs on simulated instruments are counted apart, so the lab's own series
// has no gaps for them and a simulated number can never pass for a real one.
// A supply cage's coil-system calibrations are numbered in series of their own (schema 8).
enum class CertificateSeries { calibration, simulated, coil_system, simulated_coil_system };

struct CertificateRecord {
  int64_t sequence = 0;  // assigned by issue_certificate: monotonic, never reused
  int64_t run_id = 0;
  std::string number;
  std::string issued_at;
};

// One step of a certificate's life (schema version 8), append-only so that a synced copy only
// ever gains rows: a number drafted (awaiting approval) or issued, by whom, certifying the
// run's fits up to `fit_id`; an amendment names the number it replaces and why. A certificate
// with no such row was issued when it was numbered (files of before, or no approval step).
struct CertificateLogRecord {
  int64_t id = 0;  // assigned by log_certificate: the order of the steps
  int64_t run_id = 0;
  std::string number;
  std::string action;  // "draft" | "issue"
  std::string at;
  std::string person;                 // who approved it; empty for an issue without approval
  std::optional<int64_t> fit_id;      // the run's last fit when it was drafted or issued
  std::optional<std::string> amends;  // the number it replaces
  std::string reason;                 // why it was amended
};

// A run as a listing shows it: no recipe text, no configuration, the primary model's verdict.
struct RunSummary {
  int64_t id = 0;
  std::string uuid;
  std::string dut_serial;
  std::string recipe_name;
  std::string purpose;
  RunStatus status = RunStatus::running;
  std::string started_at;
  std::optional<std::string> ended_at;
  std::optional<std::string> model;  // the first model fitted (the recipe's)
  // Its latest validation: the decision ("pass", "conditional_pass", "conditional_fail",
  // "fail") and whether that is a pass.
  std::optional<std::string> decision;
  std::optional<bool> passed;
  std::optional<std::string> certificate;
};

// One calibration of a serial for its history: the latest fit of a model of a completed
// calibration run.
struct HistoryRecord {
  int64_t run_id = 0;
  std::string started_at;
  std::string station;  // the bench it was calibrated on, as RunRecord::station
  std::optional<std::string> ended_at;
  std::string parameters_json;
  std::optional<std::string> decision;  // as RunSummary's
  std::optional<bool> passed;
  std::optional<std::string> certificate;
};

struct ValidationRecord {
  int64_t id = 0;  // assigned by add_validation
  int64_t fit_id = 0;
  int64_t run_id = 0;  // must be the fit's run
  std::string model;   // must be the fit's model
  std::string created_at;
  double limit_per_axis_nT = 0.0;
  bool passed = false;  // decision == "pass"
  double max_axis_error_nT = 0.0;
  double mean_modulus_nT = 0.0;
  double max_modulus_nT = 0.0;
  std::string vectors_json;
  std::string decision_rule = "guarded";  // "guarded" | "simple" | "non-binary"
  std::string decision = "fail";  // "pass" | "conditional_pass" | "conditional_fail" | "fail"
};

}  // namespace hb::db
