// The bench's station id (schema version 4): generated once, kept, replaced only by a plain
// configured name, and read with every run.
#include <gtest/gtest.h>

#include "db_fixture.hpp"

namespace hb::db::test {
namespace {

// "bench-" and 12 lowercase hex digits: what the store generates.
bool is_generated_id(const std::string& id) {
  return id.size() == 18 && id.rfind("bench-", 0) == 0 &&
         id.find_first_not_of("0123456789abcdef", 6) == std::string::npos;
}

TEST(DbStation, AnIdIsGeneratedOnceAndKeptAcrossOpens) {
  TempDir dir;
  const std::string path = dir.file("bench.db");
  std::string first;
  {
    Store store = Store::open(path);
    first = store.station_id();
  }
  EXPECT_TRUE(is_generated_id(first)) << first;
  EXPECT_EQ(Store::open(path).station_id(), first);
  // Another file is another bench.
  EXPECT_NE(Store::open(dir.file("other.db")).station_id(), first);
}

TEST(DbStation, AConfiguredIdReplacesItAndEveryRunReadsIt) {
  TempDir dir;
  Store store = Store::open(dir.file("bench.db"));
  RunRecord r;
  r.uuid = "u-1";
  r.started_at = "2026-01-01T00:00:00.000Z";
  const int64_t id = store.create_run(r);
  EXPECT_EQ(store.run(id)->station, store.station_id());
  store.set_station_id("cage-2");
  EXPECT_EQ(store.station_id(), "cage-2");
  EXPECT_EQ(store.run(id)->station, "cage-2");
  EXPECT_EQ(store.runs().front().station, "cage-2");
  for (const char* bad : {"", "cage 2", "../x", "a;b"}) {
    EXPECT_THROW(store.set_station_id(bad), DbError) << bad;
    EXPECT_EQ(store.station_id(), "cage-2");
  }
}

TEST(DbStation, AFileOfTheVersionBeforeGetsAnIdWhenOpened) {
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
    // What a bench of a release before the station id wrote: version 3, no station table
    // (and nothing of the versions after it).
    RawDb raw(path);
    ASSERT_EQ(raw.exec("DROP TABLE step_temperatures; DROP TABLE certificate_log; "
                       "DROP TABLE coil_points; DROP TABLE coil_calibrations; "
                       "DROP TABLE run_traceability; "
                       "DROP TABLE analysis_inputs; ALTER TABLE events DROP COLUMN value; "
                       "ALTER TABLE validations DROP COLUMN decision; "
                       "ALTER TABLE validations DROP COLUMN decision_rule; "
                       "DROP TABLE station; DELETE FROM schema_version WHERE version >= 4"),
              SQLITE_OK);
    EXPECT_EQ(raw.integer("SELECT max(version) FROM schema_version"), 3);
  }
  Store store = Store::open(path);
  EXPECT_EQ(store.schema_version(), Store::latest_schema_version());
  EXPECT_TRUE(is_generated_id(store.station_id())) << store.station_id();
  EXPECT_EQ(store.run(id)->station, store.station_id());
}

}  // namespace
}  // namespace hb::db::test
