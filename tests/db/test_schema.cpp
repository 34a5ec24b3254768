// The file itself: schema, pragmas, versions and migrations, integrity.
#include <gtest/gtest.h>

#include <fstream>

#include "db_fixture.hpp"

namespace hb::db::test {
namespace {

TEST(DbSchema, CreatesTablesInWalModeAndRecordsTheVersion) {
  TempDir dir;
  const std::string path = dir.file("bench.db");
  Store store = Store::open(path);
  EXPECT_EQ(store.schema_version(), Store::latest_schema_version());

  RawDb raw(path);
  // journal_mode is a property of the file, so a second connection sees it.
  EXPECT_EQ(raw.text("PRAGMA journal_mode"), "wal");
  for (const char* table :
       {"runs", "steps", "samples", "fits", "validations", "events", "schema_version"}) {
    EXPECT_EQ(raw.integer(std::string("SELECT count(*) FROM sqlite_schema WHERE type = 'table' "
                                      "AND name = '") +
                          table + "'"),
              1)
        << table;
  }
  EXPECT_EQ(raw.integer("SELECT max(version) FROM schema_version"), Store::latest_schema_version());
  // Reading one step's samples must not scan the whole table.
  // Column 3 of EXPLAIN QUERY PLAN is the plan's text.
  const std::string plan = raw.text(
      "EXPLAIN QUERY PLAN SELECT count(*) FROM samples WHERE step_id = 1 AND valid = 1", 3);
  EXPECT_NE(plan.find("INDEX"), std::string::npos) << plan;
}

TEST(DbSchema, ForeignKeysRefuseAStepOfAnUnknownRun) {
  TempDir dir;
  Store store = Store::open(dir.file("bench.db"));
  try {
    store.insert_planned_steps(999, {make_dwell(0, 0.0, 10)});
    FAIL() << "a step of run 999 was stored";
  } catch (const DbError& e) {
    EXPECT_EQ(e.code(), SQLITE_CONSTRAINT_FOREIGNKEY) << e.what();
    EXPECT_EQ(e.operation(), "insert_planned_steps");
  }
  RawDb raw(dir.file("bench.db"));
  EXPECT_EQ(raw.integer("SELECT count(*) FROM steps"), 0);
}

TEST(DbSchema, ReopeningKeepsDataAndAppliesNoMigrationTwice) {
  TempDir dir;
  const std::string path = dir.file("bench.db");
  int64_t id = 0;
  {
    Store store = Store::open(path);
    id = store.create_run(make_run("u-1", "SN1", "2024-05-01T10:00:00Z"));
  }
  Store again = Store::open(path);
  ASSERT_TRUE(again.run(id).has_value());
  EXPECT_EQ(again.run(id)->uuid, "u-1");
  RawDb raw(path);
  EXPECT_EQ(raw.integer("SELECT count(*) FROM schema_version"), Store::latest_schema_version());
}

TEST(DbSchema, VersionFiveTakesTheTemperatureOfEarlierEnvironmentEventsOnce) {
  TempDir dir;
  const std::string path = dir.file("bench.db");
  RunRecord r;
  r.uuid = "u-1";
  r.started_at = "2026-01-01T00:00:00.000Z";
  int64_t id = 0;
  {
    Store store = Store::open(path);
    id = store.create_run(r);
  }
  {
    // A version-4 file: the log entry is all it has of the temperature.
    RawDb raw(path);
    ASSERT_EQ(raw.exec("DROP TABLE step_temperatures; DROP TABLE certificate_log; "
                       "DROP TABLE coil_points; DROP TABLE coil_calibrations; "
                       "DROP TABLE run_traceability; "
                       "DROP TABLE analysis_inputs; ALTER TABLE events DROP COLUMN value; "
                       "ALTER TABLE validations DROP COLUMN decision; "
                       "ALTER TABLE validations DROP COLUMN decision_rule; "
                       "DELETE FROM station WHERE key <> 'id'; "
                       "DELETE FROM schema_version WHERE version >= 5"),
              SQLITE_OK);
    ASSERT_EQ(raw.exec("INSERT INTO events (run_id, at, kind, message) VALUES "
                       "(1, 't', 'environment', 'ambient temperature -3.25 °C (answered by "
                       "Grace at 2026-01-01T00:00:00.000Z)'), "
                       "(1, 't', 'prompt', 'ambient temperature 9 °C (answered by nobody)')"),
              SQLITE_OK);
  }
  Store store = Store::open(path);
  EXPECT_EQ(store.schema_version(), Store::latest_schema_version());
  const auto events = store.events(id);
  ASSERT_EQ(events.size(), 2u);
  EXPECT_EQ(events[0].value, -3.25);
  EXPECT_FALSE(events[1].value);  // only environment events record a value
  store.add_event(id, common::EventKind::environment, "ambient temperature 21 °C (answered by A)",
                  "t", 21.0);
  EXPECT_EQ(store.events(id).back().value, 21.0);
}

TEST(DbSchema, VersionSixReadsEarlierValidationsAsSimpleAcceptanceAndNumbersOn) {
  TempDir dir;
  const std::string path = dir.file("bench.db");
  int64_t id = 0;
  {
    Store store = Store::open(path);
    RunRecord r;
    r.uuid = "u-1";
    r.started_at = "2026-01-01T00:00:00.000Z";
    id = store.create_run(r);
    FitRecord f;
    f.run_id = id;
    f.model = "paper";
    f.created_at = "t";
    f.parameters_json = "{}";
    ValidationRecord v;
    v.fit_id = store.add_fit(f);
    v.run_id = id;
    v.model = "paper";
    v.created_at = "t";
    v.vectors_json = "[]";
    v.passed = true;
    store.add_validation(v);
    v.passed = false;
    store.add_validation(v);
    store.finish_run(id, common::RunStatus::completed, "", "2026-01-01T01:00:00.000Z");
    store.issue_certificate(id, "X-", CertificateSeries::calibration, "t");
  }
  {
    // What a version-5 bench wrote: `passed` alone, simple acceptance, and certificate
    // sequence 7 as the certificates table's AUTOINCREMENT numbered it.
    RawDb raw(path);
    ASSERT_EQ(raw.exec("DROP TABLE step_temperatures; DROP TABLE certificate_log; "
                       "DROP TABLE coil_points; DROP TABLE coil_calibrations; "
                       "DROP TABLE run_traceability; "
                       "ALTER TABLE analysis_inputs DROP COLUMN mounting_alignment_deg; "
                       "ALTER TABLE analysis_inputs DROP COLUMN homogeneity_rel; "
                       "ALTER TABLE analysis_inputs DROP COLUMN coil_drift_rel_per_year; "
                       "ALTER TABLE analysis_inputs DROP COLUMN reference_age_years; "
                       "ALTER TABLE analysis_inputs DROP COLUMN temperature_scale_ppm_per_C; "
                       "ALTER TABLE analysis_inputs DROP COLUMN temperature_offset_nT_per_C; "
                       "ALTER TABLE analysis_inputs DROP COLUMN temperature_range_C; "
                       "ALTER TABLE validations DROP COLUMN decision; "
                       "ALTER TABLE validations DROP COLUMN decision_rule; "
                       "ALTER TABLE analysis_inputs DROP COLUMN decision_rule; "
                       "UPDATE certificates SET sequence = 7, number = 'X-000007'; "
                       "DELETE FROM station WHERE key <> 'id'; "
                       "DELETE FROM schema_version WHERE version >= 6"),
              SQLITE_OK);
  }
  Store store = Store::open(path);
  const auto vs = store.validations(id);
  ASSERT_EQ(vs.size(), 2u);
  EXPECT_EQ(vs[0].decision, "pass");
  EXPECT_EQ(vs[1].decision, "fail");
  for (const auto& v : vs) EXPECT_EQ(v.decision_rule, "simple");
  EXPECT_EQ(store.book().size(), 6u);
  EXPECT_EQ(store.book().find_first_not_of("0123456789ABCDEF"), std::string::npos);
  // The lab's series goes on from its last number; the simulated one starts at 1.
  RunRecord r;
  r.uuid = "u-2";
  r.started_at = "2026-01-02T00:00:00.000Z";
  const int64_t second = store.create_run(r);
  r.uuid = "u-3";
  const int64_t third = store.create_run(r);
  EXPECT_EQ(store.issue_certificate(second, "X-", CertificateSeries::calibration, "t").number,
            "X-000008");
  EXPECT_EQ(store.issue_certificate(third, "SIM-X-", CertificateSeries::simulated, "t").number,
            "SIM-X-000001");
  // Another file has another book.
  EXPECT_NE(Store::open(dir.file("other.db")).book(), store.book());
}

TEST(DbSchema, AnalysisInputsAreStoredOncePerRunAndReadBack) {
  TempDir dir;
  Store store = Store::open(dir.file("bench.db"));
  RunRecord r;
  r.uuid = "u-1";
  r.started_at = "2026-01-01T00:00:00.000Z";
  const int64_t id = store.create_run(r);
  EXPECT_FALSE(store.analysis_inputs(id));
  AnalysisInputsRecord in;
  in.run_id = id;
  in.models = {"paper", "affine"};
  in.estimator = "paper";
  in.coil_constant_rel = 1e-4;
  in.orthogonality_deg = 0.01;
  in.residual_field_nT = 0.5;
  in.reference_magnetometer_nT = 0.2;
  store.set_analysis_inputs(in);
  auto back = store.analysis_inputs(id);
  ASSERT_TRUE(back);
  EXPECT_EQ(back->models, in.models);
  EXPECT_EQ(back->estimator, "paper");
  EXPECT_EQ(back->coil_constant_rel, 1e-4);
  EXPECT_EQ(back->reference_magnetometer_nT, 0.2);
  EXPECT_FALSE(back->sensor_repeatability_nT);
  in.sensor_repeatability_nT = 3.0;
  in.models = {"paper-no-b"};
  store.set_analysis_inputs(in);  // replaces
  back = store.analysis_inputs(id);
  EXPECT_EQ(back->models, std::vector<std::string>{"paper-no-b"});
  EXPECT_EQ(back->sensor_repeatability_nT, 3.0);
  in.models = {"paper,affine"};
  EXPECT_THROW(store.set_analysis_inputs(in), DbError);
}

TEST(DbSchema, RefusesAFileWithANewerSchemaVersion) {
  TempDir dir;
  const std::string path = dir.file("bench.db");
  { Store store = Store::open(path); }
  const int newer = Store::latest_schema_version() + 1;
  {
    RawDb raw(path);
    ASSERT_EQ(
        raw.exec("INSERT INTO schema_version (version) VALUES (" + std::to_string(newer) + ")"),
        SQLITE_OK);
  }
  try {
    Store store = Store::open(path);
    FAIL() << "a version " << newer << " file was opened";
  } catch (const DbError& e) {
    const std::string what = e.what();
    EXPECT_EQ(e.operation(), "open");
    EXPECT_NE(what.find(path), std::string::npos) << what;
    EXPECT_NE(what.find("schema version " + std::to_string(newer)), std::string::npos) << what;
    EXPECT_NE(what.find("use a newer bench"), std::string::npos) << what;
  }
  RawDb raw(path);
  EXPECT_EQ(raw.integer("SELECT max(version) FROM schema_version"), newer);
}

TEST(DbSchema, RefusesFilesThatAreNotABenchStore) {
  TempDir dir;
  const std::string foreign = dir.file("other.db");
  ASSERT_EQ(RawDb(foreign, true).exec("CREATE TABLE accounts (id INTEGER PRIMARY KEY)"), SQLITE_OK);
  EXPECT_THROW(Store::open(foreign), DbError);
  RawDb raw(foreign);
  EXPECT_EQ(raw.integer("SELECT count(*) FROM sqlite_schema WHERE name = 'runs'"), 0);

  const std::string text = dir.file("notes.db");
  std::ofstream(text) << "this is a text file, not a database, and long enough to be read\n";
  try {
    Store store = Store::open(text);
    FAIL() << "a text file was opened as a store";
  } catch (const DbError& e) {
    EXPECT_EQ(e.code(), SQLITE_NOTADB) << e.what();
  }
}

TEST(DbSchema, IntegrityCheckIsOkAndReportsAnOrphanSample) {
  TempDir dir;
  const std::string path = dir.file("bench.db");
  Store store = Store::open(path);
  const int64_t run = store.create_run(make_run("u-1", "SN1", "2024-05-01T10:00:00Z"));
  store.insert_planned_steps(run, {make_dwell(0, 0.0, 3)});
  store.start_step(run, 0, Vec3{0, 0, 0}, "2024-05-01T10:00:01Z");
  store.complete_step(run, 0, make_samples(0, 3), Vec3{0, 0, 0}, "2024-05-01T10:00:02Z");
  EXPECT_EQ(store.integrity_check(), "ok");

  // Only a connection that switched foreign keys off can leave an orphan behind.
  RawDb raw(path);
  ASSERT_EQ(raw.exec("PRAGMA foreign_keys = OFF; INSERT INTO samples (step_id, seq, t_s, x_nT, "
                     "y_nT, z_nT, raw_x, raw_y, raw_z, valid) VALUES (77, 0, 0, 0, 0, 0, 0, 0, 0, "
                     "1)"),
            SQLITE_OK);
  const std::string report = store.integrity_check();
  EXPECT_NE(report, "ok");
  EXPECT_NE(report.find("samples"), std::string::npos) << report;
}

// Version 9 adds the steps of a certificate's life. A file of version 8 gets the table empty:
// its certificates have no steps logged, which reads as issued when numbered; the steps
// logged from then on come back in order, and a step that is neither a draft nor an issue is
// refused.
TEST(DbSchema, VersionNineLogsTheStepsOfACertificatesLife) {
  TempDir dir;
  const std::string path = dir.file("bench.db");
  int64_t id = 0;
  {
    Store store = Store::open(path);
    id = store.create_run(make_run("u-1", "SN1", "2026-01-01T00:00:00Z"));
    store.finish_run(id, common::RunStatus::completed, "", "2026-01-01T01:00:00.000Z");
    store.issue_certificate(id, "X-", CertificateSeries::calibration, "t0");
  }
  {
    RawDb raw(path);
    ASSERT_EQ(raw.exec("DROP TABLE certificate_log; DROP TABLE step_temperatures; "
                       "DELETE FROM schema_version WHERE version >= 9"),
              SQLITE_OK);
  }
  Store store = Store::open(path);
  EXPECT_EQ(store.schema_version(), Store::latest_schema_version());
  EXPECT_TRUE(store.certificate_log(id).empty());
  CertificateLogRecord issue;
  issue.run_id = id;
  issue.number = "X-000001";
  issue.action = "issue";
  issue.at = "t1";
  issue.person = "Ada";
  issue.fit_id = 3;
  store.log_certificate(issue);
  CertificateLogRecord amendment;
  amendment.run_id = id;
  amendment.action = "draft";
  amendment.at = "t2";
  amendment.amends = "X-000001";
  amendment.reason = "typo";
  const auto made = store.amend_certificate("X-", CertificateSeries::calibration, amendment);
  EXPECT_EQ(made.number, "X-000002");  // the series counts on, never the same number twice
  const auto log = store.certificate_log(id);
  ASSERT_EQ(log.size(), 2u);
  EXPECT_EQ(log[0].person, "Ada");
  EXPECT_EQ(log[0].fit_id, 3);
  EXPECT_EQ(log[1].number, "X-000002");
  EXPECT_EQ(log[1].amends, "X-000001");
  EXPECT_EQ(log[1].reason, "typo");
  EXPECT_FALSE(log[1].fit_id);
  issue.action = "withdraw";
  EXPECT_THROW(store.log_certificate(issue), DbError);
}

}  // namespace
}  // namespace hb::db::test
