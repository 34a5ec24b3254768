// The temperatures of a thermal run's dwells (schema version 10): one per dwell, read
// back in plan order, and added to a file of the version before when it is opened.
#include <gtest/gtest.h>

#include "db_fixture.hpp"

namespace hb::db::test {
namespace {

TEST(DbStepTemperatures, AreStoredOncePerDwellAndReadBackInPlanOrder) {
  TempDir dir;
  Store store = Store::open(dir.file("bench.db"));
  const int64_t id = store.create_run(make_run("u-1", "SN1", "2024-05-01T10:00:00Z"));
  store.insert_planned_steps(id, {make_dwell(0, 0.0, 3), make_dwell(1, 0.0, 3)});
  store.start_step(id, 1, std::nullopt, "t1");
  store.record_step_temperature(id, {1, 2, 40.0, 40.05, 39.98});
  store.start_step(id, 0, std::nullopt, "t0");
  store.record_step_temperature(id, {0, 1, -20.0, -20.01, -19.97});
  const auto t = store.step_temperatures(id);
  ASSERT_EQ(t.size(), 2u);
  EXPECT_EQ(t[0].idx, 0);
  EXPECT_EQ(t[0].plateau, 1);
  EXPECT_EQ(t[0].plateau_C, -20.0);
  EXPECT_EQ(t[0].air_C, -20.01);
  EXPECT_EQ(t[0].dut_C, -19.97);
  EXPECT_EQ(t[1].idx, 1);
  EXPECT_EQ(t[1].dut_C, 39.98);
  // A dwell redone (after a resume) has the temperature of its last run.
  store.record_step_temperature(id, {1, 2, 40.0, 41.0, 41.5});
  ASSERT_EQ(store.step_temperatures(id).size(), 2u);
  EXPECT_EQ(store.step_temperatures(id)[1].dut_C, 41.5);
  // A pending step has no temperature yet.
  EXPECT_THROW(store.record_step_temperature(id, {5, 0, 0.0, 0.0, 0.0}), DbError);
}

TEST(DbStepTemperatures, AFileOfVersionSevenGainsTheTable) {
  TempDir dir;
  const std::string path = dir.file("bench.db");
  { Store store = Store::open(path); }
  {
    RawDb raw(path);
    ASSERT_EQ(
        raw.exec("DROP TABLE step_temperatures; DELETE FROM schema_version WHERE version >= 10"),
        SQLITE_OK);
  }
  Store store = Store::open(path);
  EXPECT_EQ(store.schema_version(), Store::latest_schema_version());
  EXPECT_GE(Store::latest_schema_version(), 8);
  RawDb raw(path);
  EXPECT_EQ(raw.integer("SELECT count(*) FROM sqlite_schema WHERE name = 'step_temperatures'"), 1);
}

}  // namespace
}  // namespace hb::db::test
