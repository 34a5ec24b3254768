// A sync killed with SIGKILL at several moments, or cut off by the server, then run again:
// every run is in the central store exactly once and whole, at every moment in between too.
#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>

#include <gtest/gtest.h>

#include <chrono>
#include <functional>
#include <thread>

#include "fleet_support.hpp"

namespace hb::fleet_test {
namespace {

constexpr int kRuns = 5;

class FleetKill : public FleetTest {
 protected:
  void SetUp() override {
    FleetTest::SetUp();
    if (HasFatalFailure()) return;
    // The paper's procedure: 16 430 samples a run, so a run's COPY lasts long enough to be
    // caught in the middle.
    for (int i = 0; i < kRuns; ++i)
      ASSERT_LE(
          calibrate("a.db", "SN-" + std::to_string(i % 2), i + 1, "", "recipes/hmr2300-paper.json")
              .exit_code,
          1);
  }

  // `bench sync` as a child process whose pid is bench's own (exec, not a shell's child).
  pid_t start_sync() {
    const std::string cmd = "cd " + quote(dir_.string()) + " && exec " + quote(HB_BENCH_EXE) +
                            " sync --to " + quote(uri_) + " --db a.db >sync.out 2>sync.err";
    const pid_t pid = fork();
    if (pid == 0) {
      execl("/bin/sh", "sh", "-c", cmd.c_str(), static_cast<char*>(nullptr));
      _exit(127);
    }
    return pid;
  }

  // Polls `ready` (every millisecond, at most 20 s); true once it held.
  static bool when(const std::function<bool()>& ready) {
    const auto until = std::chrono::steady_clock::now() + std::chrono::seconds(20);
    while (std::chrono::steady_clock::now() < until) {
      if (ready()) return true;
      std::this_thread::sleep_for(std::chrono::milliseconds(1));
    }
    return false;
  }

  bool copying_samples() {
    return pg_count(
               "SELECT count(*) FROM pg_stat_activity WHERE state = 'active' AND "
               "query LIKE 'COPY samples%'") > 0;
  }
  long long central_runs() { return pg_count("SELECT count(*) FROM runs"); }

  // Every run the central store holds is whole: each of its tables has as many rows as the
  // bench's copy of that run. Returns how many runs it holds.
  long long check_whole() {
    // Killed before the schema's transaction committed: nothing at all, which is whole too.
    if (pg_text("SELECT to_regclass('runs') IS NULL") == "t") return 0;
    const std::string rows = pg_text(
        "SELECT r.local_id, (SELECT count(*) FROM steps WHERE run_id = r.id), "
        "(SELECT count(*) FROM samples WHERE run_id = r.id), "
        "(SELECT count(*) FROM fits WHERE run_id = r.id), "
        "(SELECT count(*) FROM validations WHERE run_id = r.id), "
        "(SELECT count(*) FROM events WHERE run_id = r.id), "
        "(SELECT count(*) FROM run_digests WHERE run_id = r.id) FROM runs r ORDER BY r.local_id");
    long long n = 0;
    std::istringstream in(rows);
    for (std::string line; std::getline(in, line);) {
      if (line.empty()) continue;
      ++n;
      std::vector<long long> v;
      std::istringstream f(line);
      for (std::string x; std::getline(f, x, '|');) v.push_back(std::stoll(x));
      const std::string id = std::to_string(v[0]);
      const auto db = dir_ / "a.db";
      EXPECT_EQ(v[1], sqlite_count(db, "SELECT count(*) FROM steps WHERE run_id = " + id)) << id;
      EXPECT_EQ(v[2], sqlite_count(db,
                                   "SELECT count(*) FROM samples s JOIN steps t ON t.id = "
                                   "s.step_id WHERE t.run_id = " +
                                       id))
          << id;
      EXPECT_EQ(v[3], sqlite_count(db, "SELECT count(*) FROM fits WHERE run_id = " + id)) << id;
      EXPECT_EQ(v[4], sqlite_count(db, "SELECT count(*) FROM validations WHERE run_id = " + id))
          << id;
      EXPECT_EQ(v[5], sqlite_count(db, "SELECT count(*) FROM events WHERE run_id = " + id)) << id;
      EXPECT_GT(v[6], 0) << id;
    }
    EXPECT_EQ(pg_count("SELECT count(DISTINCT uuid) FROM runs"), n);
    return n;
  }

  void kill_and_reap(pid_t pid) {
    ::kill(pid, SIGKILL);
    int status = 0;
    waitpid(pid, &status, 0);
    EXPECT_TRUE(WIFSIGNALED(status)) << "the sync ended before it could be killed";
  }
};

TEST_F(FleetKill, KilledAtSeveralMomentsThenRunAgainLeavesEveryRunOnceAndWhole) {
  const std::string before = e2e::slurp(dir_ / "a.db");
  // 1. Right away: while it connects or creates the schema.
  kill_and_reap(start_sync());
  EXPECT_LE(check_whole(), 0 + kRuns);
  // 2. In the middle of the first run's samples COPY: nothing of that run may be visible.
  pid_t pid = start_sync();
  ASSERT_TRUE(when([&] { return copying_samples(); }));
  const long long held = central_runs();
  kill_and_reap(pid);
  // The run being copied is absent, or (when its COPY ended in the instant before the kill)
  // present whole: check_whole() checks each run it finds.
  const long long after = check_whole();
  EXPECT_GE(after, held);
  EXPECT_LE(after, held + 1);
  // 3. After two runs committed, during the third.
  pid = start_sync();
  ASSERT_TRUE(when([&] { return central_runs() >= 2; }));
  ASSERT_TRUE(when([&] { return copying_samples(); }));
  kill_and_reap(pid);
  const long long partial = check_whole();
  EXPECT_GE(partial, 2);
  EXPECT_LT(partial, kRuns);

  // Run again to the end: the rest is added, nothing twice.
  const auto done = sync("a.db");
  ASSERT_EQ(done.exit_code, 0) << done.err;
  EXPECT_EQ(done.out.find("synced " + std::to_string(kRuns - partial) + " run"), 0u) << done.out;
  EXPECT_NE(done.out.find(", " + std::to_string(partial) + " already present"), std::string::npos)
      << done.out;
  EXPECT_EQ(check_whole(), kRuns);
  const auto local = local_counts("a.db"), central = central_counts();
  for (const char* t : kRunTables) EXPECT_EQ(central.at(t), local.at(t)) << t;
  // The bench's own database was only read, every time.
  EXPECT_EQ(e2e::slurp(dir_ / "a.db"), before);
}

TEST_F(FleetKill, AConnectionCutMidCopyFailsTheSyncWhichTheNextOneCompletes) {
  const pid_t pid = start_sync();
  ASSERT_TRUE(when([&] { return copying_samples(); }));
  // The server ends the sync's session, as a network cut or a server restart would: the
  // session, whatever it is doing by then (its COPY may have ended the instant before; the
  // runs after it are still to come), not only a session still in COPY.
  ASSERT_NE(pg_text("SELECT pg_terminate_backend(pid) FROM pg_stat_activity WHERE pid <> "
                    "pg_backend_pid() AND datname = current_database() AND backend_type = "
                    "'client backend'"),
            "")
      << "the sync's session was gone before it could be cut";
  int status = 0;
  waitpid(pid, &status, 0);
  ASSERT_TRUE(WIFEXITED(status));
  EXPECT_EQ(WEXITSTATUS(status), 3);
  const std::string err = e2e::slurp(dir_ / "sync.err");
  EXPECT_EQ(err.rfind("bench: central store postgresql://", 0), 0u) << err;
  const long long held = check_whole();
  EXPECT_LT(held, kRuns);

  const auto done = sync("a.db");
  ASSERT_EQ(done.exit_code, 0) << done.err;
  EXPECT_EQ(check_whole(), kRuns);
}

}  // namespace
}  // namespace hb::fleet_test
