// bench sync at the limits of the central store: several benches creating it at once, and a
// store whose tables another session keeps locked.
#include <gtest/gtest.h>

#include <signal.h>

#include <chrono>
#include <fstream>
#include <future>
#include <thread>

#include "fleet_support.hpp"

namespace hb::fleet_test {
namespace {

class FleetSyncLimits : public FleetTest {};

// Every first sync into an empty store creates its schema or waits for the one that does;
// none takes the half-made store for another program's database. (On this test cluster,
// which commits without fsync, the race seldom shows; concurrent_first_sync.sh runs the same
// on a pg_virtualenv cluster, where it did in most trials.)
TEST_F(FleetSyncLimits, ConcurrentFirstSyncsIntoAnEmptyStoreAllSucceed) {
  for (const char* db : {"a.db", "b.db", "c.db"})
    ASSERT_EQ(calibrate(db, std::string("SN-") + db[0], db[0]).exit_code, 0);
  for (int trial = 0; trial < 3; ++trial) {
    SCOPED_TRACE("trial " + std::to_string(trial));
    const std::string uri = pg().create_database();
    std::string script;
    for (const char* db : {"a", "b", "c"})
      script += quote(HB_BENCH_EXE) + " sync --to " + quote(uri) + " --db " + db + ".db >" + db +
                ".out 2>" + db + ".err; echo $? >" + db + ".rc & ";
    // Another session in the middle of creating a table the benches look for when they
    // start: they must not remember its absence once the first of them made the schema.
    // (Under load one bench's first look falls within another's creating transaction.)
    PGconn* holder = PQconnectdb(uri.c_str());
    ASSERT_EQ(PQstatus(holder), CONNECTION_OK) << PQerrorMessage(holder);
    PQclear(PQexec(holder, "BEGIN"));
    PQclear(PQexec(holder, "CREATE TABLE schema_version (version integer)"));
    std::thread release([holder] {
      std::this_thread::sleep_for(std::chrono::milliseconds(1500));
      PQclear(PQexec(holder, "ROLLBACK"));
    });
    const auto all = shell(script + "wait");
    release.join();
    PQfinish(holder);
    ASSERT_EQ(all.exit_code, 0);
    for (const char* db : {"a", "b", "c"}) {
      const std::string base = dir_ / db;
      EXPECT_EQ(e2e::slurp(base + ".rc"), "0\n") << db << ": " << e2e::slurp(base + ".err");
    }
    EXPECT_EQ(pg().count(PgCluster::db_of(uri), "SELECT count(*) FROM runs"), 3);
  }
}

// A session that holds a lock on the central tables makes a sync give up after its
// lock_timeout (10 s unless the URI says otherwise) with exit 3 and the reason, instead of
// waiting as long as the lock is held.
TEST_F(FleetSyncLimits, ASyncGivesUpOnALockHeldElsewhereAndSaysWhy) {
  ASSERT_EQ(calibrate("a.db", "SN-1", 1).exit_code, 0);
  ASSERT_EQ(calibrate("b.db", "SN-2", 2).exit_code, 0);
  ASSERT_EQ(sync("a.db").exit_code, 0);
  PGconn* holder = PQconnectdb(uri_.c_str());
  ASSERT_EQ(PQstatus(holder), CONNECTION_OK) << PQerrorMessage(holder);
  PQclear(PQexec(holder, "BEGIN"));
  PGresult* locked = PQexec(holder, "LOCK TABLE runs IN ACCESS EXCLUSIVE MODE");
  ASSERT_EQ(PQresultStatus(locked), PGRES_COMMAND_OK) << PQerrorMessage(holder);
  PQclear(locked);
  // The lock is let go once the syncs below are done, or after 40 s whatever happens, so a
  // sync that waits for it ends too.
  std::promise<void> done;
  std::thread release([holder, finished = done.get_future()] {
    finished.wait_for(std::chrono::seconds(40));
    PQclear(PQexec(holder, "ROLLBACK"));
  });

  const auto t0 = std::chrono::steady_clock::now();
  const auto s = sync("b.db");
  const double took_s =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  EXPECT_EQ(s.exit_code, 3) << s.err;
  EXPECT_NE(s.err.find("lock timeout"), std::string::npos) << s.err;
  EXPECT_NE(s.err.find("another session holds a lock"), std::string::npos) << s.err;
  EXPECT_LT(took_s, 25.0) << "the sync waited for the lock";
  // The URI sets its own limit.
  const auto quick =
      bench("sync --to " + quote(uri_ + "&options=-c%20lock_timeout%3D1s") + " --db b.db");
  EXPECT_EQ(quick.exit_code, 3) << quick.err;
  EXPECT_NE(quick.err.find("lock timeout"), std::string::npos) << quick.err;

  done.set_value();
  release.join();
  PQfinish(holder);
  // Once the lock is gone the same sync goes through.
  EXPECT_EQ(sync("b.db").exit_code, 0);
}

// A station whose finished run cannot be synced (a lock held on the central store) goes back
// to idle when the sync gives up, and a signal while it waits ends the station at once.
TEST_F(FleetSyncLimits, TheStationIsNotHeldByASyncThatWaits) {
  std::filesystem::create_directories(dir_ / "recipes");
  std::filesystem::copy_file(repo("recipes/quick.json"), dir_ / "recipes/quick.json");
  e2e::spit(dir_ / "bench.json", json{{"station", {{"sync_to", uri_}}}}.dump());
  ASSERT_EQ(calibrate("a.db", "SN-1", 1).exit_code, 0);
  ASSERT_EQ(sync("a.db").exit_code, 0);  // the schema exists, so a lock on runs holds a sync
  PGconn* holder = PQconnectdb(uri_.c_str());
  ASSERT_EQ(PQstatus(holder), CONNECTION_OK) << PQerrorMessage(holder);
  PQclear(PQexec(holder, "BEGIN"));
  PQclear(PQexec(holder, "LOCK TABLE runs IN ACCESS EXCLUSIVE MODE"));

  const auto started = shell("(" + quote(HB_BENCH_EXE) +
                             " serve --listen 127.0.0.1:0 --db bench.db --recipes recipes "
                             "--report-dir reports --config bench.json >serve.out 2>serve.err & "
                             "echo $! >serve.pid)");
  ASSERT_EQ(started.exit_code, 0);
  std::string url;
  for (int i = 0; i < 200 && url.empty(); ++i) {
    std::this_thread::sleep_for(std::chrono::milliseconds(50));
    const std::string out = e2e::slurp(dir_ / "serve.out");
    if (const auto at = out.find("http://"); at != std::string::npos && out.back() == '\n')
      url = out.substr(at, out.find('\n', at) - at);
  }
  ASSERT_FALSE(url.empty()) << e2e::slurp(dir_ / "serve.err");
  const pid_t pid = std::stoi(e2e::slurp(dir_ / "serve.pid"));
  auto status = [&] { return shell("curl -s " + quote(url + "api/status")).out; };
  ASSERT_EQ(shell("curl -s -X POST -H 'Content-Type: application/json' -d '{\"recipe\": "
                  "\"quick\"}' " +
                  quote(url + "api/runs"))
                .exit_code,
            0);
  // Measured, analysed, then the sync waits for the lock: the station says analysing.
  bool analysing = false;
  for (int i = 0; i < 200 && !analysing; ++i) {
    std::this_thread::sleep_for(std::chrono::milliseconds(50));
    analysing = status().find("\"state\":\"analysing\"") != std::string::npos;
  }
  ASSERT_TRUE(analysing) << status();
  std::this_thread::sleep_for(std::chrono::milliseconds(1500));
  ASSERT_NE(status().find("\"state\":\"analysing\""), std::string::npos) << status();

  const auto t0 = std::chrono::steady_clock::now();
  kill(pid, SIGTERM);
  bool gone = false;
  while (!gone && std::chrono::steady_clock::now() - t0 < std::chrono::seconds(30)) {
    std::this_thread::sleep_for(std::chrono::milliseconds(20));
    gone = kill(pid, 0) != 0 ||
           e2e::slurp("/proc/" + std::to_string(pid) + "/stat").find(") Z") != std::string::npos;
  }
  const double took_s =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  PQclear(PQexec(holder, "ROLLBACK"));
  PQfinish(holder);
  EXPECT_TRUE(gone);
  // Without the cancel it ends only when the lock times out (10 s); with it, in a moment. Half
  // that is the line, a margin for a loaded or sanitized build.
  EXPECT_LT(took_s, 5.0) << "the station took " << took_s << " s to end\n"
                         << e2e::slurp(dir_ / "serve.err");
  // The run is stored complete; its failed sync is on it, for the next sync to retry.
  EXPECT_EQ(sqlite_count(dir_ / "bench.db", "SELECT count(*) FROM runs WHERE status = 'completed'"),
            1);
  EXPECT_EQ(
      sqlite_count(dir_ / "bench.db", "SELECT count(*) FROM events WHERE kind = 'sync_failed'"), 1);
  EXPECT_EQ(sync("bench.db").exit_code, 0);
}

}  // namespace
}  // namespace hb::fleet_test
