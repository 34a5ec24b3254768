#include "schema.hpp"

#include <array>
#include <string>

#include "sqlite.hpp"

namespace hb::db::detail {
namespace {

// Version 1. Times are ISO 8601 UTC text. A REAL column that may hold a not-a-number
// reading is nullable, because SQLite stores NaN as NULL; the store reads NULL back as NaN.
constexpr const char* kV1 = R"sql(
CREATE TABLE runs (
  id INTEGER PRIMARY KEY,
  uuid TEXT UNIQUE NOT NULL,
  recipe_name TEXT NOT NULL,
  recipe_text TEXT NOT NULL,
  recipe_sha256 TEXT NOT NULL,
  config_json TEXT NOT NULL,
  coil_model TEXT NOT NULL,
  coil_serial TEXT NOT NULL,
  coil_firmware TEXT NOT NULL,
  mag_model TEXT NOT NULL,
  mag_serial TEXT NOT NULL,
  mag_firmware TEXT NOT NULL,
  dut_serial TEXT NOT NULL,
  operator TEXT NOT NULL,
  software_version TEXT NOT NULL,
  seed INTEGER,
  started_at TEXT NOT NULL,
  ended_at TEXT,
  status TEXT NOT NULL DEFAULT 'running'
    CHECK (status IN ('running', 'completed', 'failed', 'aborted', 'interrupted')),
  reason TEXT,
  owner_pid INTEGER,
  lease_until TEXT
);
CREATE INDEX runs_dut_serial ON runs (dut_serial, started_at);

CREATE TABLE steps (
  id INTEGER PRIMARY KEY,
  run_id INTEGER NOT NULL REFERENCES runs (id) ON DELETE CASCADE,
  idx INTEGER NOT NULL CHECK (idx >= 0),
  kind TEXT NOT NULL CHECK (kind IN ('dwell', 'power_cycle', 'prompt', 'wait')),
  role TEXT NOT NULL CHECK (role IN ('none', 'zero_field', 'fit', 'check', 'validation')),
  label TEXT NOT NULL,
  source TEXT NOT NULL,
  field_x_nT REAL NOT NULL,
  field_y_nT REAL NOT NULL,
  field_z_nT REAL NOT NULL,
  settle_s REAL NOT NULL,
  samples_planned INTEGER NOT NULL CHECK (samples_planned >= 0),
  tolerance_nT REAL NOT NULL,
  session INTEGER,
  limit_per_axis_nT REAL,
  readback_start_x_nT REAL,
  readback_start_y_nT REAL,
  readback_start_z_nT REAL,
  readback_end_x_nT REAL,
  readback_end_y_nT REAL,
  readback_end_z_nT REAL,
  status TEXT NOT NULL DEFAULT 'pending'
    CHECK (status IN ('pending', 'running', 'completed', 'failed', 'skipped')),
  started_at TEXT,
  ended_at TEXT,
  n_valid INTEGER NOT NULL DEFAULT 0,
  n_invalid INTEGER NOT NULL DEFAULT 0,
  UNIQUE (run_id, idx)
);

-- The UNIQUE (step_id, seq) index is also the index on step_id: a separate one would only
-- double the cost of every insert.
CREATE TABLE samples (
  id INTEGER PRIMARY KEY,
  step_id INTEGER NOT NULL REFERENCES steps (id) ON DELETE CASCADE,
  seq INTEGER NOT NULL,
  t_s REAL NOT NULL,
  x_nT REAL,
  y_nT REAL,
  z_nT REAL,
  raw_x INTEGER NOT NULL,
  raw_y INTEGER NOT NULL,
  raw_z INTEGER NOT NULL,
  valid INTEGER NOT NULL CHECK (valid IN (0, 1)),
  UNIQUE (step_id, seq)
);

-- UNIQUE (id, run_id, model) is redundant as a key but lets validations reference the
-- triple, so a validation can never name a fit of another run or model.
CREATE TABLE fits (
  id INTEGER PRIMARY KEY,
  run_id INTEGER NOT NULL REFERENCES runs (id) ON DELETE CASCADE,
  model TEXT NOT NULL,
  created_at TEXT NOT NULL,
  software_version TEXT NOT NULL,
  parameters_json TEXT NOT NULL,
  B0_x_nT REAL,
  B0_y_nT REAL,
  B0_z_nT REAL,
  b_x_nT REAL,
  b_y_nT REAL,
  b_z_nT REAL,
  cond_A REAL,
  UNIQUE (id, run_id, model)
);
CREATE INDEX fits_run_model ON fits (run_id, model);

CREATE TABLE validations (
  id INTEGER PRIMARY KEY,
  fit_id INTEGER NOT NULL,
  run_id INTEGER NOT NULL REFERENCES runs (id) ON DELETE CASCADE,
  model TEXT NOT NULL,
  created_at TEXT NOT NULL,
  limit_per_axis_nT REAL NOT NULL,
  passed INTEGER NOT NULL CHECK (passed IN (0, 1)),
  max_axis_error_nT REAL,
  mean_modulus_nT REAL,
  max_modulus_nT REAL,
  vectors_json TEXT NOT NULL,
  FOREIGN KEY (fit_id, run_id, model) REFERENCES fits (id, run_id, model) ON DELETE CASCADE
);
CREATE INDEX validations_fit ON validations (fit_id, run_id, model);
CREATE INDEX validations_run_model ON validations (run_id, model);

CREATE TABLE events (
  id INTEGER PRIMARY KEY,
  run_id INTEGER NOT NULL REFERENCES runs (id) ON DELETE CASCADE,
  at TEXT NOT NULL,
  kind TEXT NOT NULL,
  message TEXT NOT NULL
);
CREATE INDEX events_run ON events (run_id);
)sql";

// Version 2: what a run is for (a calibration that earns a certificate, or a check), who it
// was for, and the certificates issued. A certificate's sequence is AUTOINCREMENT so a number
// is never given twice, even after a row is deleted. The index serves a serial's history and
// its latest calibration however many runs the file holds.
constexpr const char* kV2 = R"sql(
ALTER TABLE runs ADD COLUMN purpose TEXT NOT NULL DEFAULT 'calibration'
  CHECK (purpose IN ('calibration', 'check'));
ALTER TABLE runs ADD COLUMN customer TEXT NOT NULL DEFAULT '';
CREATE INDEX runs_serial_purpose ON runs (dut_serial, purpose, status, started_at);
-- Every command looks for runs left running by a dead process: only those are indexed.
CREATE INDEX runs_running ON runs (id) WHERE status = 'running';

CREATE TABLE certificates (
  sequence INTEGER PRIMARY KEY AUTOINCREMENT,
  run_id INTEGER NOT NULL UNIQUE REFERENCES runs (id) ON DELETE CASCADE,
  number TEXT NOT NULL UNIQUE,
  issued_at TEXT NOT NULL
);
)sql";
// Version 3: the power session of every step, which the session-referenced estimator pairs
// sweeps by. Rows of a file of an earlier version keep NULL; the analysis then counts the stored
// power cycles, which gives the same numbers for every plan.
constexpr const char* kV3 = "ALTER TABLE steps ADD COLUMN power_session INTEGER;";

// Version 4: the bench's station id, under which the fleet's central store keys its runs
// (docs/fleet.md). Generated once, when the file is created or migrated, so a bench that never
// names itself still has a stable id; a configured `station.id` replaces it. A key/value table,
// so more facts about the bench need no further migration.
constexpr const char* kV4 = R"sql(
CREATE TABLE station (
  key TEXT PRIMARY KEY,
  value TEXT NOT NULL
);
INSERT INTO station (key, value) VALUES ('id', 'bench-' || lower(hex(randomblob(6))));
)sql";

// Version 5: what a run's analysis is told when the run starts, typed: the models to fit (the
// recipe's first), the estimator and the station's Type-B terms. The analysis reads these
// instead of parsing the stored recipe and configuration again. A run of an earlier version
// has no row; its analysis inputs are derived once from its stored recipe and configuration.
// And the value an event records, typed (the ambient temperature in °C of an `environment`
// event), taken once from the log entries of the runs recorded before it had a column.
constexpr const char* kV5 = R"sql(
CREATE TABLE analysis_inputs (
  run_id INTEGER PRIMARY KEY REFERENCES runs (id) ON DELETE CASCADE,
  models TEXT NOT NULL,
  estimator TEXT NOT NULL,
  coil_constant_rel REAL NOT NULL,
  orthogonality_deg REAL NOT NULL,
  residual_field_nT REAL NOT NULL,
  reference_magnetometer_nT REAL NOT NULL,
  sensor_repeatability_nT REAL
);
ALTER TABLE events ADD COLUMN value REAL;
UPDATE events SET value = CAST(substr(message, 21, instr(message, ' °C') - 21) AS REAL)
  WHERE kind = 'environment' AND message LIKE 'ambient temperature % °C%';
)sql";

// Version 6: one decision per validation under a rule the recipe names. A validation stored
// before kept only `passed`, which was simple acceptance: it reads as that decision under
// that rule. A run's analysis inputs gain the rule; a run recorded before had none in its
// recipe, so it is judged under the default, guarded acceptance. And the file's book: a short
// tag generated once per file that a configured station's certificate numbers carry, so two
// files of one station never give the same number; and the last number of each certificate
// series, the real one going on from the sequence it used before.
constexpr const char* kV6 = R"sql(
ALTER TABLE analysis_inputs ADD COLUMN decision_rule TEXT NOT NULL DEFAULT 'guarded';
ALTER TABLE validations ADD COLUMN decision_rule TEXT NOT NULL DEFAULT 'simple';
ALTER TABLE validations ADD COLUMN decision TEXT;
UPDATE validations SET decision = CASE passed WHEN 1 THEN 'pass' ELSE 'fail' END;
INSERT INTO station (key, value) VALUES ('book', upper(hex(randomblob(3))));
INSERT INTO station (key, value)
  SELECT 'last certificate', coalesce(max(sequence), 0) FROM certificates;
INSERT INTO station (key, value) VALUES ('last simulated certificate', 0);
)sql";

// Version 7: the Type-B terms a lab states besides the coils' own (the sensor's mounting, the
// field's homogeneity, the coil constant's drift since the reference's calibration and the
// sensor's temperature coefficients). A run recorded before stated none of them: 0.
constexpr const char* kV7 = R"sql(
ALTER TABLE analysis_inputs ADD COLUMN mounting_alignment_deg REAL NOT NULL DEFAULT 0;
ALTER TABLE analysis_inputs ADD COLUMN homogeneity_rel REAL NOT NULL DEFAULT 0;
ALTER TABLE analysis_inputs ADD COLUMN coil_drift_rel_per_year REAL NOT NULL DEFAULT 0;
ALTER TABLE analysis_inputs ADD COLUMN reference_age_years REAL NOT NULL DEFAULT 0;
ALTER TABLE analysis_inputs ADD COLUMN temperature_scale_ppm_per_C REAL NOT NULL DEFAULT 0;
ALTER TABLE analysis_inputs ADD COLUMN temperature_offset_nT_per_C REAL NOT NULL DEFAULT 0;
ALTER TABLE analysis_inputs ADD COLUMN temperature_range_C REAL NOT NULL DEFAULT 0;
)sql";

// Version 8: a supply cage's coil-system calibrations (docs/cage.md). The sweep's levels with
// what the reference and the supplies' readback gave; the calibration's document with its
// number, station and due date, a number of a series of its own in `certificates`; and what
// each run rests on (the coil calibration and the reference magnetometer's certificate), which
// `bench trace` follows back from a standard found out of tolerance.
constexpr const char* kV8 = R"sql(
CREATE TABLE coil_points (
  run_id INTEGER NOT NULL REFERENCES runs (id) ON DELETE CASCADE,
  idx INTEGER NOT NULL CHECK (idx >= 0),
  axis INTEGER NOT NULL CHECK (axis IN (0, 1, 2)),
  set_A REAL NOT NULL,
  samples INTEGER NOT NULL,
  current_x_A REAL NOT NULL, current_y_A REAL NOT NULL, current_z_A REAL NOT NULL,
  current_sd_x_A REAL NOT NULL, current_sd_y_A REAL NOT NULL, current_sd_z_A REAL NOT NULL,
  field_x_nT REAL NOT NULL, field_y_nT REAL NOT NULL, field_z_nT REAL NOT NULL,
  field_sd_x_nT REAL NOT NULL, field_sd_y_nT REAL NOT NULL, field_sd_z_nT REAL NOT NULL,
  PRIMARY KEY (run_id, idx)
);
CREATE TABLE coil_calibrations (
  run_id INTEGER PRIMARY KEY REFERENCES runs (id) ON DELETE CASCADE,
  number TEXT NOT NULL UNIQUE,
  station_id TEXT NOT NULL,
  calibrated_at TEXT NOT NULL,
  due TEXT NOT NULL,
  reference_certificate TEXT NOT NULL,
  document_json TEXT NOT NULL
);
CREATE TABLE run_traceability (
  run_id INTEGER PRIMARY KEY REFERENCES runs (id) ON DELETE CASCADE,
  coil_calibration TEXT,
  reference_certificate TEXT
);
CREATE INDEX run_traceability_coil ON run_traceability (coil_calibration);
CREATE INDEX run_traceability_reference ON run_traceability (reference_certificate);
INSERT INTO station (key, value) VALUES ('last coil calibration', 0);
INSERT INTO station (key, value) VALUES ('last simulated coil calibration', 0);
)sql";

// Version 9: the life of a certificate after its number, for a lab that reviews before it
// issues and amends rather than rewrites: each draft, issue and amendment one row, appended
// and never changed, so a status is read from the rows and a synced copy only gains rows. A
// certificate of before has none: it was issued when it was numbered.
constexpr const char* kV9 = R"sql(
CREATE TABLE certificate_log (
  id INTEGER PRIMARY KEY,
  run_id INTEGER NOT NULL REFERENCES runs (id) ON DELETE CASCADE,
  number TEXT NOT NULL,
  action TEXT NOT NULL CHECK (action IN ('draft', 'issue')),
  at TEXT NOT NULL,
  person TEXT NOT NULL DEFAULT '',
  fit_id INTEGER,
  amends TEXT,
  reason TEXT NOT NULL DEFAULT ''
);
CREATE INDEX certificate_log_run ON certificate_log (run_id);
)sql";

// Version 10: the temperature of a dwell of a thermal run: the plateau it ran in (its number and
// setpoint) and the chamber's air and DUT probe over the dwell. A table of its own, one row per
// dwell of a plateau; a run without a chamber has none.
constexpr const char* kV10 = R"sql(
CREATE TABLE step_temperatures (
  step_id INTEGER PRIMARY KEY REFERENCES steps (id) ON DELETE CASCADE,
  plateau INTEGER NOT NULL CHECK (plateau >= 0),
  plateau_C REAL NOT NULL,
  air_C REAL NOT NULL,
  dut_C REAL NOT NULL
);
)sql";

constexpr std::array<Migration, 10> kMigrations{{{1, kV1},
                                                 {2, kV2},
                                                 {3, kV3},
                                                 {4, kV4},
                                                 {5, kV5},
                                                 {6, kV6},
                                                 {7, kV7},
                                                 {8, kV8},
                                                 {9, kV9},
                                                 {10, kV10}}};

int latest(std::span<const Migration> list) { return list.empty() ? 0 : list.back().version; }

[[noreturn]] void refuse_newer(int version, int known) {
  throw DbError("open", "the file has schema version " + std::to_string(version) +
                            " but this software knows versions up to " + std::to_string(known) +
                            "; use a newer bench");
}

}  // namespace

std::span<const Migration> migrations() { return kMigrations; }

int file_version(sqlite3* db, const char* operation) {
  Statement has_table(db,
                      "SELECT count(*) FROM sqlite_schema "
                      "WHERE type = 'table' AND name = 'schema_version'",
                      operation);
  has_table.step();
  if (sqlite3_column_int64(has_table.get(), 0) == 0) return 0;
  Statement version(db, "SELECT coalesce(max(version), 0) FROM schema_version", operation);
  version.step();
  return static_cast<int>(sqlite3_column_int64(version.get(), 0));
}

int migrate(sqlite3* db) {
  constexpr const char* op = "open";
  const auto list = migrations();
  const int known = latest(list);
  // Checked before taking the write lock: opening an up-to-date file writes nothing.
  int version = file_version(db, op);
  if (version > known) {
    refuse_newer(version, known);
  }
  if (version == known) return version;

  Transaction tx(db, op);
  // Read again under the lock: another process may have migrated meanwhile.
  version = file_version(db, op);
  if (version > known) {
    refuse_newer(version, known);
  }
  if (version == 0) {
    Statement objects(db, "SELECT count(*) FROM sqlite_schema", op);
    objects.step();
    if (sqlite3_column_int64(objects.get(), 0) != 0) {
      throw DbError(op, "the file is an SQLite database but not a bench store (no schema_version)");
    }
    exec(db, op, "CREATE TABLE schema_version (version INTEGER PRIMARY KEY)");
  }
  Statement record(db, "INSERT INTO schema_version (version) VALUES (?)", op);
  for (const Migration& m : list) {
    if (m.version <= version) continue;
    exec(db, op, m.sql);
    record.bind(m.version).run();
    record.reset();
    version = m.version;
  }
  tx.commit();
  return version;
}

}  // namespace hb::db::detail
