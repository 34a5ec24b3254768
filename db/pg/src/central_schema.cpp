// The central schema as forward migrations, as the SQLite store's: migration N turns a
// version N-1 database into version N; a released migration is never edited.
//
// Columns keep the names they have in a bench's SQLite file (the sync copies rows by column
// name), so a column added there is added here under the same name by a new migration. Times
// stay ISO 8601 text, compared byte-wise (COLLATE "C"), so they read back exactly as the bench
// wrote them and order the same as in SQLite.
#include <array>
#include <span>
#include <string>

#include "central_impl.hpp"

namespace hb::db::pg::detail {
namespace {

struct Migration {
  int version;
  const char* sql;
};

// Version 1.
//  - runs: `id` is the central id; `local_id` the run's id in its bench's database; `month`
//    the first day of the month the run started (the samples' partition).
//  - run_digests: per run and table, the columns, the row count and the SHA-256 of the rows
//    as the bench held them when synced (every table but samples), so a later sync can tell
//    "nothing new", "rows appended" and "a different run" apart without reading samples back
//    (docs/fleet.md). The column list makes a column added later by a migration harmless:
//    the digest is recomputed over the columns it was made of.
//  - the children keep their bench's ids (fits, validations, events) or plan index (steps,
//    samples), keyed together with the central run id.
//  - samples: partitioned by month; no foreign key (it would cost a trigger per row of every
//    COPY): its rows are only ever written and deleted with their run's, in one transaction.
constexpr const char* kV1 = R"sql(
CREATE TABLE stations (
  id text PRIMARY KEY,
  first_sync timestamptz NOT NULL DEFAULT now(),
  last_sync timestamptz NOT NULL DEFAULT now()
);

CREATE TABLE runs (
  id bigserial PRIMARY KEY,
  station text NOT NULL REFERENCES stations (id),
  local_id bigint NOT NULL,
  uuid text NOT NULL UNIQUE,
  recipe_name text NOT NULL,
  recipe_text text NOT NULL,
  recipe_sha256 text NOT NULL,
  config_json text NOT NULL,
  coil_model text NOT NULL,
  coil_serial text NOT NULL,
  coil_firmware text NOT NULL,
  mag_model text NOT NULL,
  mag_serial text NOT NULL,
  mag_firmware text NOT NULL,
  dut_serial text NOT NULL,
  operator text NOT NULL,
  software_version text NOT NULL,
  seed bigint,
  started_at text COLLATE "C" NOT NULL,
  ended_at text COLLATE "C",
  status text NOT NULL CHECK (status <> 'running'),
  reason text,
  owner_pid bigint,
  lease_until text,
  month date NOT NULL,
  synced_at timestamptz NOT NULL DEFAULT now()
);
CREATE INDEX runs_dut_serial ON runs (dut_serial, started_at);
CREATE INDEX runs_station ON runs (station, local_id);

CREATE TABLE run_digests (
  run_id bigint NOT NULL REFERENCES runs (id) ON DELETE CASCADE,
  tbl text NOT NULL,
  columns text NOT NULL,
  rows bigint NOT NULL,
  sha256 text NOT NULL,
  PRIMARY KEY (run_id, tbl)
);

CREATE TABLE steps (
  run_id bigint NOT NULL REFERENCES runs (id) ON DELETE CASCADE,
  idx integer NOT NULL CHECK (idx >= 0),
  kind text NOT NULL,
  role text NOT NULL,
  label text NOT NULL,
  source text NOT NULL,
  field_x_nT double precision NOT NULL,
  field_y_nT double precision NOT NULL,
  field_z_nT double precision NOT NULL,
  settle_s double precision NOT NULL,
  samples_planned bigint NOT NULL,
  tolerance_nT double precision NOT NULL,
  session bigint,
  limit_per_axis_nT double precision,
  readback_start_x_nT double precision,
  readback_start_y_nT double precision,
  readback_start_z_nT double precision,
  readback_end_x_nT double precision,
  readback_end_y_nT double precision,
  readback_end_z_nT double precision,
  status text NOT NULL,
  started_at text COLLATE "C",
  ended_at text COLLATE "C",
  n_valid bigint NOT NULL,
  n_invalid bigint NOT NULL,
  PRIMARY KEY (run_id, idx)
);

CREATE TABLE samples (
  run_id bigint NOT NULL,
  month date NOT NULL,
  step_idx integer NOT NULL,
  seq bigint NOT NULL,
  t_s double precision NOT NULL,
  x_nT double precision,
  y_nT double precision,
  z_nT double precision,
  raw_x integer NOT NULL,
  raw_y integer NOT NULL,
  raw_z integer NOT NULL,
  valid boolean NOT NULL,
  PRIMARY KEY (run_id, step_idx, seq, month)
) PARTITION BY RANGE (month);

CREATE TABLE fits (
  run_id bigint NOT NULL REFERENCES runs (id) ON DELETE CASCADE,
  id bigint NOT NULL,
  model text NOT NULL,
  created_at text COLLATE "C" NOT NULL,
  software_version text NOT NULL,
  parameters_json text NOT NULL,
  B0_x_nT double precision,
  B0_y_nT double precision,
  B0_z_nT double precision,
  b_x_nT double precision,
  b_y_nT double precision,
  b_z_nT double precision,
  cond_A double precision,
  PRIMARY KEY (run_id, id)
);

CREATE TABLE validations (
  run_id bigint NOT NULL,
  id bigint NOT NULL,
  fit_id bigint NOT NULL,
  model text NOT NULL,
  created_at text COLLATE "C" NOT NULL,
  limit_per_axis_nT double precision NOT NULL,
  passed boolean NOT NULL,
  max_axis_error_nT double precision,
  mean_modulus_nT double precision,
  max_modulus_nT double precision,
  vectors_json text NOT NULL,
  PRIMARY KEY (run_id, id),
  FOREIGN KEY (run_id, fit_id) REFERENCES fits (run_id, id) ON DELETE CASCADE
);

CREATE TABLE events (
  run_id bigint NOT NULL REFERENCES runs (id) ON DELETE CASCADE,
  id bigint NOT NULL,
  at text COLLATE "C" NOT NULL,
  kind text NOT NULL,
  message text NOT NULL,
  PRIMARY KEY (run_id, id)
);
)sql";

// Version 2: what the benches' schema versions 2 and 3 added. A run's purpose and customer
// (defaults as on the bench, so the rows of runs synced before read as the bench's migrated
// rows do), the serial's index by purpose for its history and latest calibration, each step's
// power session, and the certificates. A certificate keeps the bench's sequence, which is only
// unique on its bench; its number is unique across the fleet, so two benches that gave one
// number to two runs cannot both store it.
constexpr const char* kV2 = R"sql(
ALTER TABLE runs ADD COLUMN purpose text NOT NULL DEFAULT 'calibration'
  CHECK (purpose IN ('calibration', 'check'));
ALTER TABLE runs ADD COLUMN customer text NOT NULL DEFAULT '';
CREATE INDEX runs_serial_purpose ON runs (dut_serial, purpose, status, started_at);

ALTER TABLE steps ADD COLUMN power_session bigint;

CREATE TABLE certificates (
  run_id bigint PRIMARY KEY REFERENCES runs (id) ON DELETE CASCADE,
  sequence bigint NOT NULL,
  number text NOT NULL UNIQUE,
  issued_at text COLLATE "C" NOT NULL
);
)sql";

// Version 3: what the benches' schema version 5 added that the central store keeps: the value
// an event records (the ambient temperature of an `environment` event). A run's analysis
// inputs stay on its bench, where its analysis runs.
constexpr const char* kV3 = "ALTER TABLE events ADD COLUMN value double precision;";

// Version 4: what the benches' schema version 6 added to a validation: its decision rule and
// its one decision. A validation synced before kept only `passed`, simple acceptance.
constexpr const char* kV4 = R"sql(
ALTER TABLE validations ADD COLUMN decision_rule text NOT NULL DEFAULT 'simple';
ALTER TABLE validations ADD COLUMN decision text;
UPDATE validations SET decision = CASE WHEN passed THEN 'pass' ELSE 'fail' END;
)sql";

// Version 5: what the benches' schema version 8 added, each step of a certificate's life
// (drafted, issued, amended), appended on the bench and copied like its events.
constexpr const char* kV5 = R"sql(
CREATE TABLE certificate_log (
  run_id bigint NOT NULL REFERENCES runs (id) ON DELETE CASCADE,
  id bigint NOT NULL,
  number text NOT NULL,
  action text NOT NULL CHECK (action IN ('draft', 'issue')),
  at text COLLATE "C" NOT NULL,
  person text NOT NULL DEFAULT '',
  fit_id bigint,
  amends text,
  reason text NOT NULL DEFAULT '',
  PRIMARY KEY (run_id, id)
);
)sql";

constexpr std::array<Migration, 5> kMigrations{{{1, kV1}, {2, kV2}, {3, kV3}, {4, kV4}, {5, kV5}}};

// Any constant, the same in every bench: migrations of one database never run side by side.
constexpr const char* kMigrationLock = "SELECT pg_advisory_xact_lock(7239001)";
constexpr const char* kPartitionLock = "SELECT pg_advisory_xact_lock(7239002)";

std::string next_month(const std::string& month) {
  int y = std::stoi(month.substr(0, 4));
  int m = std::stoi(month.substr(5, 2)) + 1;
  if (m == 13) {
    m = 1;
    ++y;
  }
  const std::string mm = (m < 10 ? "0" : "") + std::to_string(m);
  return std::to_string(y) + "-" + mm + "-01";
}

bool is_month(const std::string& s) {
  if (s.size() != 10 || s[4] != '-' || s[7] != '-' || s.substr(8) != "01") return false;
  for (std::size_t i : {0u, 1u, 2u, 3u, 5u, 6u})
    if (s[i] < '0' || s[i] > '9') return false;
  const int m = std::stoi(s.substr(5, 2));
  return m >= 1 && m <= 12;
}

}  // namespace

int latest_version() { return kMigrations.back().version; }

namespace {

// Whether a table of that name is on the search path, read from pg_class itself: to_regclass
// asks the session's catalog cache, which may still remember "no such table" from before
// another session's schema was committed (an advisory lock does not refresh it), and then two
// benches syncing into an empty store at once took the new store for a foreign one.
bool has_table(Conn& c, const char* op, const char* name) {
  return c.exec(op,
                "SELECT EXISTS (SELECT 1 FROM pg_catalog.pg_class t JOIN pg_catalog.pg_namespace n "
                "ON n.oid = t.relnamespace WHERE t.relname = $1 AND "
                "n.nspname = ANY (current_schemas(false)))",
                Params().add(name))
             .text(0, 0) == "t";
}

}  // namespace

int schema_version(Conn& c) {
  constexpr const char* op = "schema_version";
  if (!has_table(c, op, "schema_version")) return 0;
  return static_cast<int>(
      c.exec(op, "SELECT coalesce(max(version), 0) FROM schema_version").integer(0, 0));
}

int migrate(Conn& c) {
  constexpr const char* op = "migrate";
  const int known = latest_version();
  auto refuse_newer = [&](int v) {
    throw DbError(op, c.display() + ": the central store has schema version " + std::to_string(v) +
                          " but this software knows versions up to " + std::to_string(known) +
                          "; use a newer bench");
  };
  // Checked before any lock: an up-to-date database is opened without writing.
  int version = schema_version(c);
  if (version > known) refuse_newer(version);
  if (version == known) return version;

  Tx tx(c, op);
  c.exec(op, kMigrationLock);
  version = schema_version(c);  // again under the lock: another bench may have migrated
  if (version > known) refuse_newer(version);
  if (version == 0) {
    if (has_table(c, op, "runs"))
      throw DbError(op, c.display() +
                            ": the database has a table `runs` but no schema_version: it is not "
                            "a bench central store");
    c.exec(op,
           "CREATE TABLE schema_version (version integer PRIMARY KEY, "
           "applied_at timestamptz NOT NULL DEFAULT now())");
  }
  for (const Migration& m : kMigrations) {
    if (m.version <= version) continue;
    c.exec(op, m.sql);
    c.exec(op, "INSERT INTO schema_version (version) VALUES ($1)", Params().add(m.version));
    version = m.version;
  }
  tx.commit();
  return version;
}

void ensure_partition(CentralStore::Impl& impl, const std::string& month) {
  constexpr const char* op = "create partition";
  if (impl.partitions.contains(month)) return;
  if (!is_month(month)) throw DbError(op, "'" + month + "' is not the first day of a month");
  const std::string name = "samples_y" + month.substr(0, 4) + "m" + month.substr(5, 2);
  Conn& c = *impl.conn;
  // In its own short transaction, before the run's: creating a partition locks the parent
  // table, which must not stay locked for a whole run's copy. The lock serialises two benches
  // creating the same month.
  Tx tx(c, op);
  c.exec(op, kPartitionLock);
  c.exec(op, "CREATE TABLE IF NOT EXISTS " + name + " PARTITION OF samples FOR VALUES FROM ('" +
                 month + "') TO ('" + next_month(month) + "')");
  tx.commit();
  impl.partitions.insert(month);
}

}  // namespace hb::db::pg::detail
