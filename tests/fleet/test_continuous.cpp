// Continuous sync: `bench run --sync-to` and the configuration's station.sync_to sync a run
// when it ends; a failed sync never fails the run, is logged on it, and the next sync retries.
#include <gtest/gtest.h>

#include "fleet_support.hpp"

namespace hb::fleet_test {
namespace {

class FleetContinuous : public FleetTest {};

TEST_F(FleetContinuous, ARunSyncsWhenItEndsAndAFailedSyncIsLoggedAndRetried) {
  const auto first =
      calibrate("a.db", "SN-1", 1, "", "recipes/quick.json", "--sync-to " + quote(uri_));
  ASSERT_EQ(first.exit_code, 0) << first.err;
  EXPECT_NE(first.err.find("synced 1 run ("), std::string::npos) << first.err;
  EXPECT_EQ(pg_count("SELECT count(*) FROM runs"), 1);

  // The central store cannot be reached: the run still passes, and says why it is not synced.
  const std::string down = "postgresql://fleet:hunter2secret@127.0.0.1:1/x?connect_timeout=2";
  const auto second =
      calibrate("a.db", "SN-2", 2, "", "recipes/quick.json", "--sync-to " + quote(down));
  ASSERT_EQ(second.exit_code, 0) << second.err;
  EXPECT_NE(
      second.err.find("bench: run 2: sync to postgresql://fleet@127.0.0.1:1/x?connect_timeout=2 "
                      "failed: "),
      std::string::npos)
      << second.err;
  EXPECT_EQ(second.err.find("hunter2secret"), std::string::npos);
  EXPECT_EQ(sqlite_count(dir_ / "a.db",
                         "SELECT count(*) FROM events WHERE run_id = 2 AND kind = 'sync_failed' "
                         "AND message NOT LIKE '%hunter2secret%'"),
            1);
  EXPECT_EQ(pg_count("SELECT count(*) FROM runs"), 1);

  // The next sync, here the configuration's station.sync_to after the next run, takes both.
  const std::string cfg = station_config("c", "cage-3", "");
  e2e::spit(dir_ / cfg, R"({"station": {"id": "cage-3", "sync_to": ")" + uri_ + "\"}}");
  const auto third = calibrate("a.db", "SN-3", 3, cfg);
  ASSERT_EQ(third.exit_code, 0) << third.err;
  EXPECT_NE(third.err.find("synced 2 runs ("), std::string::npos) << third.err;
  EXPECT_NE(third.err.find("1 already present"), std::string::npos) << third.err;
  // The failed attempt travels with its run.
  EXPECT_EQ(pg_count("SELECT count(*) FROM events e JOIN runs r ON r.id = e.run_id "
                     "WHERE r.local_id = 2 AND e.kind = 'sync_failed'"),
            1);
  const auto local = local_counts("a.db"), central = central_counts();
  for (const char* t : kRunTables) EXPECT_EQ(central.at(t), local.at(t)) << t;
}

TEST_F(FleetContinuous, ABadStationIdIsRefusedBeforeTheRunStarts) {
  const std::string cfg = station_config("bad", "cage 1/../x");
  const auto r =
      calibrate("a.db", "SN-1", 1, cfg, "recipes/quick.json", "--sync-to " + quote(uri_));
  EXPECT_EQ(r.exit_code, 2) << r.err;
  EXPECT_NE(r.err.find("station.id"), std::string::npos) << r.err;
  EXPECT_EQ(sqlite_count(dir_ / "a.db", "SELECT count(*) FROM runs"), 0);
  // So is a URI no sync could use.
  const auto uri = calibrate("a.db", "SN-1", 1, "", "recipes/quick.json",
                             "--sync-to 'postgresql://u:pw@h:99999/x'");
  EXPECT_EQ(uri.exit_code, 2) << uri.err;
  EXPECT_NE(uri.err.find("bench: postgresql://u@h:99999/x: not a valid PostgreSQL URI: port"),
            std::string::npos)
      << uri.err;
  EXPECT_EQ(sqlite_count(dir_ / "a.db", "SELECT count(*) FROM runs"), 0);
}

}  // namespace
}  // namespace hb::fleet_test
