// Safe stops of a real `bench` process and a database another process is reading. The runs
// are paced with --sim-speed so a signal can arrive mid-run.
#include <signal.h>

#include "hb/db/store.hpp"
#include "test_resume_support.hpp"

namespace hb::e2e {
namespace {

class Safety : public ProcessTest {
 protected:
  // The paper recipe paced at 1000 lab s per s (~1.8 s), announced on stderr once stored.
  // Each run's output goes to files of its own: a second run must not find the first one's
  // announcement and be signalled before it can take signals.
  pid_t start_paced_run(const std::string& speed = "1000") {
    const std::string name = "run-" + std::to_string(++runs_);
    const pid_t pid = spawn({"run", repo("recipes/hmr2300-paper.json"), "--db", "bench.db",
                             "--quiet", "--sim-speed", speed},
                            dir_ / (name + ".out"), dir_ / (name + ".err"));
    EXPECT_TRUE(wait_for_text(pid, dir_ / (name + ".err"), "run 1 ("));
    return pid;
  }
  int runs_ = 0;
};

TEST_F(Safety, CtrlCHammeredStopsSafelyKeepsTheSamplesAndExitsThree) {
  const pid_t pid = start_paced_run();
  std::this_thread::sleep_for(std::chrono::milliseconds(200));  // into the zero-field sessions
  // An impatient operator: Ctrl-C every 2 ms until bench is gone, so the later ones land
  // while it is stopping. None may cut the safe state short.
  int sent = 0;
  int status = 0;
  while (waitpid(pid, &status, WNOHANG) == 0) {
    kill(pid, SIGINT);
    ++sent;
    std::this_thread::sleep_for(std::chrono::milliseconds(2));
  }
  ASSERT_TRUE(WIFEXITED(status)) << "ended by a signal after " << sent << " Ctrl-C";
  EXPECT_EQ(WEXITSTATUS(status), 3);

  Query q(dir_ / "bench.db");
  EXPECT_EQ(q.text("SELECT status FROM runs WHERE id = 1"), "aborted");
  EXPECT_EQ(q.text("SELECT reason FROM runs WHERE id = 1"), "stopped by the operator (signal)");
  EXPECT_GT(std::stoi(q.text("SELECT count(*) FROM samples")), 0);
  EXPECT_EQ(q.text("SELECT count(*) FROM steps WHERE status = 'failed'"), "1");
  // The run log ends with the controller's own account of the safe state.
  const auto last = q.text("SELECT message FROM events WHERE kind = 'safe-state' ORDER BY id DESC");
  EXPECT_NE(last.find("setpoint zero"), std::string::npos) << last;
  EXPECT_NE(last.find("output off"), std::string::npos) << last;
  EXPECT_EQ(q.text("SELECT count(*) FROM events WHERE kind = 'aborted'"), "1");
  EXPECT_EQ(db::Store::open((dir_ / "bench.db").string()).integrity_check(), "ok");

  // An aborted run is final: it is not interrupted, and resume refuses it.
  const auto r = bench("resume 1 --db bench.db --quiet");
  EXPECT_EQ(r.exit_code, 2) << r.err;
  EXPECT_NE(r.err.find("run 1 is aborted: only an interrupted run can be resumed"),
            std::string::npos)
      << r.err;
}

TEST_F(Safety, SigtermAndSighupStopSafelyToo) {
  for (const int sig : {SIGTERM, SIGHUP}) {
    SCOPED_TRACE(sig);
    std::filesystem::remove(dir_ / "bench.db");
    const pid_t pid = start_paced_run();
    std::this_thread::sleep_for(std::chrono::milliseconds(100));
    kill(pid, sig);
    EXPECT_EQ(wait_exit(pid), 3);
    Query q(dir_ / "bench.db");
    EXPECT_EQ(q.text("SELECT status FROM runs ORDER BY id DESC"), "aborted");
    EXPECT_NE(q.text("SELECT message FROM events WHERE kind = 'safe-state' ORDER BY id DESC")
                  .find("output off"),
              std::string::npos);
  }
}

TEST_F(Safety, ALiveRunIsNeverTakenForDeadByAnotherCommand) {
  const pid_t pid = start_paced_run();
  const auto runs = bench("runs --db bench.db");
  EXPECT_EQ(runs.exit_code, 0) << runs.err;
  EXPECT_NE(runs.out.find("running"), std::string::npos) << runs.out;
  EXPECT_EQ(runs.err.find("interrupted"), std::string::npos) << runs.err;
  const auto resume = bench("resume 1 --db bench.db --quiet");
  EXPECT_EQ(resume.exit_code, 2);
  EXPECT_NE(resume.err.find("is running: only an interrupted run can be resumed (process " +
                            std::to_string(pid) + " is still running it)"),
            std::string::npos)
      << resume.err;
  EXPECT_EQ(wait_exit(pid), 0) << slurp(dir_ / "run.err");
  EXPECT_EQ(Query(dir_ / "bench.db").text("SELECT status FROM runs WHERE id = 1"), "completed");
}

TEST_F(Safety, AReaderHoldingATransactionOpenNeitherBlocksNorCorruptsTheRun) {
  // A first run makes the file; a technician then opens it and keeps a read transaction.
  ASSERT_EQ(bench("run " + quote(repo("recipes/quick.json")) + " --db bench.db --quiet").exit_code,
            0);
  sqlite3* reader = nullptr;
  ASSERT_EQ(sqlite3_open_v2((dir_ / "bench.db").c_str(), &reader, SQLITE_OPEN_READONLY, nullptr),
            SQLITE_OK);
  auto count = [&](const char* sql) {
    sqlite3_stmt* st = nullptr;
    EXPECT_EQ(sqlite3_prepare_v2(reader, sql, -1, &st, nullptr), SQLITE_OK);
    long long n = -1;
    if (sqlite3_step(st) == SQLITE_ROW) n = sqlite3_column_int64(st, 0);
    sqlite3_finalize(st);
    return n;
  };
  ASSERT_EQ(sqlite3_exec(reader, "BEGIN", nullptr, nullptr, nullptr), SQLITE_OK);
  const long long before = count("SELECT count(*) FROM samples");  // the snapshot starts here
  ASSERT_GT(before, 0);

  const auto r =
      bench("run " + quote(repo("recipes/hmr2300-paper.json")) + " --db bench.db --quiet");
  EXPECT_EQ(r.exit_code, 0) << r.err;
  // `bench report` reads beside it as well.
  const auto rep = bench("report --run 2 --format json --db bench.db");
  EXPECT_EQ(rep.exit_code, 0) << rep.err;
  EXPECT_EQ(count("SELECT count(*) FROM samples"), before);  // still its own snapshot
  ASSERT_EQ(sqlite3_exec(reader, "COMMIT", nullptr, nullptr, nullptr), SQLITE_OK);
  EXPECT_EQ(count("SELECT count(*) FROM samples WHERE valid = 1 AND step_id IN "
                  "(SELECT id FROM steps WHERE run_id = 2)"),
            16400);
  sqlite3_close(reader);
  EXPECT_EQ(Query(dir_ / "bench.db").text("SELECT status FROM runs WHERE id = 2"), "completed");
  EXPECT_EQ(db::Store::open((dir_ / "bench.db").string()).integrity_check(), "ok");
}

}  // namespace
}  // namespace hb::e2e
