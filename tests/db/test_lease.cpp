// Liveness of running runs: a run is taken for abandoned only when no live process holds its
// lease, and a resume takes it over in one step.
#include <gtest/gtest.h>
#include <sys/wait.h>
#include <unistd.h>

#include <csignal>
#include <filesystem>

#include "db_fixture.hpp"

namespace hb::db::test {
namespace {

class DbLease : public ::testing::Test {
 protected:
  std::vector<StepRecord> plan() const {
    return {make_dwell(0, 0.0, 4), make_dwell(1, 500.0, 4), make_dwell(2, 1000.0, 4)};
  }
  TempDir dir_;
  std::string path_ = dir_.file("bench.db");
  Store store_ = Store::open(path_);
};

TEST_F(DbLease, ARunWhoseLeaseIsHeldIsLeftAloneAndOneWhoseLeaseIsFreeIsInterrupted) {
  std::optional<Store::StartedRun> started =
      store_.start_run(make_run("u-live", "SN1", "2024-05-01T10:00:00Z"), plan());
  const int64_t id = started->id;
  EXPECT_EQ(store_.steps(id).size(), 3u);
  ASSERT_TRUE(std::filesystem::exists(started->lease.file()));

  Store other = Store::open(path_);
  EXPECT_TRUE(other.interrupt_dead_runs("2024-05-01T10:01:00Z").empty());
  EXPECT_STREQ(common::to_string(other.run(id)->status), "running");

  started.reset();  // the owner is gone without finishing: the lock is released
  const auto dead = other.interrupt_dead_runs("2024-05-01T10:02:00Z");
  ASSERT_EQ(dead.size(), 1u);
  EXPECT_EQ(dead[0].id, id);
  EXPECT_STREQ(common::to_string(dead[0].status), "interrupted");
  EXPECT_EQ(dead[0].reason, "process died (pid 4242)");
  EXPECT_EQ(dead[0].ended_at, "2024-05-01T10:02:00Z");
  const auto events = other.events(id);
  ASSERT_FALSE(events.empty());
  EXPECT_STREQ(common::to_string(events.back().kind), "interrupted");
  EXPECT_FALSE(std::filesystem::exists(other.lease_file("u-live")));
  EXPECT_TRUE(other.interrupt_dead_runs("2024-05-01T10:03:00Z").empty());  // only once
}

TEST_F(DbLease, ARunWithoutALeaseFileIsAbandonedAndFinishedRunsAreNeverTouched) {
  const int64_t bare = store_.create_run(make_run("u-bare", "SN1", "2024-05-01T10:00:00Z"));
  const int64_t done = store_.create_run(make_run("u-done", "SN1", "2024-05-01T11:00:00Z"));
  store_.finish_run(done, common::RunStatus::aborted, "stopped by the operator",
                    "2024-05-01T11:05:00Z");
  const auto dead = store_.interrupt_dead_runs("2024-05-01T12:00:00Z");
  ASSERT_EQ(dead.size(), 1u);
  EXPECT_EQ(dead[0].id, bare);
  EXPECT_STREQ(common::to_string(store_.run(done)->status), "aborted");
  EXPECT_EQ(store_.run(done)->reason, "stopped by the operator");
}

TEST_F(DbLease, AFinishedRunRemovesItsLeaseFile) {
  auto started = store_.start_run(make_run("u-1", "SN1", "2024-05-01T10:00:00Z"), plan());
  store_.finish_run(started.id, common::RunStatus::completed, "", "2024-05-01T10:30:00Z");
  started.lease.release_and_remove();
  EXPECT_FALSE(std::filesystem::exists(store_.lease_file("u-1")));
  EXPECT_TRUE(store_.interrupt_dead_runs("2024-05-01T11:00:00Z").empty());
  EXPECT_STREQ(common::to_string(store_.run(started.id)->status), "completed");
}

TEST_F(DbLease, TheLeaseFileIsTheSameWhateverPathNamesTheDatabase) {
  const std::string link = dir_.file("link.db");
  std::filesystem::create_symlink(path_, link);
  Store via_link = Store::open(link);
  EXPECT_EQ(via_link.lease_file("u-1"), store_.lease_file("u-1"));
  auto started = store_.start_run(make_run("u-1", "SN1", "2024-05-01T10:00:00Z"), plan());
  EXPECT_TRUE(via_link.interrupt_dead_runs("2024-05-01T10:01:00Z").empty());
  EXPECT_THROW(store_.lease_file("../evil"), DbError);
}

TEST_F(DbLease, TheKernelFreesTheLeaseOfAKilledProcess) {
  // A child process starts a run and is killed with SIGKILL: no code of it runs afterwards.
  int ready[2];
  ASSERT_EQ(pipe(ready), 0);
  const pid_t child = fork();
  ASSERT_GE(child, 0);
  if (child == 0) {
    Store own = Store::open(path_);
    auto started = own.start_run(make_run("u-kid", "SN1", "2024-05-01T10:00:00Z"), plan());
    own.start_step(started.id, 0, Vec3{0, 0, 0}, "2024-05-01T10:00:01Z");
    const char c = 'r';
    [[maybe_unused]] auto n = write(ready[1], &c, 1);
    pause();
    _exit(0);
  }
  close(ready[1]);
  char c = 0;
  ASSERT_EQ(read(ready[0], &c, 1), 1);
  close(ready[0]);
  EXPECT_TRUE(store_.interrupt_dead_runs("2024-05-01T10:00:02Z").empty());  // alive
  kill(child, SIGKILL);
  int status = 0;
  waitpid(child, &status, 0);
  ASSERT_TRUE(WIFSIGNALED(status));
  const auto dead = store_.interrupt_dead_runs("2024-05-01T10:00:03Z");
  ASSERT_EQ(dead.size(), 1u);
  EXPECT_STREQ(common::to_string(dead[0].status), "interrupted");
  EXPECT_STREQ(common::to_string(store_.steps(dead[0].id)[0].status),
               "running");  // left as the process left it
  EXPECT_EQ(store_.integrity_check(), "ok");
}

TEST_F(DbLease, ResumeTakesOverAnInterruptedRunAndResetsWhatIsRedone) {
  int64_t id = 0;
  {
    auto started = store_.start_run(make_run("u-1", "SN1", "2024-05-01T10:00:00Z"), plan());
    id = started.id;
    store_.start_step(id, 0, Vec3{0, 0, 0}, "t1");
    store_.complete_step(id, 0, make_samples(0, 4), Vec3{0, 0, 0}, "t2");
    store_.start_step(id, 1, Vec3{500, 0, 0}, "t3");
    store_.complete_step(id, 1, make_samples(0, 4), Vec3{500, 0, 0}, "t4");
    store_.start_step(id, 2, Vec3{1000, 0, 0}, "t5");
    store_.append_samples(id, 2, make_samples(0, 2));
  }
  EXPECT_THROW(store_.resume_run(id, 77, 1, "resumed", "t6"), DbError);  // still running
  ASSERT_EQ(store_.interrupt_dead_runs("t6").size(), 1u);

  // Redo from step 1: step 0 keeps its samples, steps 1 and 2 start again empty.
  auto lease = store_.resume_run(id, 77, 1, "resumed by pid 77 from step 1", "t7");
  const auto r = store_.run(id);
  EXPECT_STREQ(common::to_string(r->status), "running");
  EXPECT_EQ(r->owner_pid, 77);
  EXPECT_FALSE(r->reason.has_value());
  EXPECT_FALSE(r->ended_at.has_value());
  const auto steps = store_.steps(id);
  EXPECT_STREQ(common::to_string(steps[0].status), "completed");
  EXPECT_EQ(steps[0].n_valid, 4);
  EXPECT_STREQ(common::to_string(steps[1].status), "pending");
  EXPECT_STREQ(common::to_string(steps[2].status), "pending");
  EXPECT_EQ(store_.count_samples(id, false), 4);
  EXPECT_STREQ(common::to_string(store_.events(id).back().kind), "resumed");
  EXPECT_EQ(store_.events(id).back().message, "resumed by pid 77 from step 1");

  // The resumer is the live owner now: nobody takes the run away, nobody resumes it twice.
  Store other = Store::open(path_);
  EXPECT_TRUE(other.interrupt_dead_runs("t8").empty());
  EXPECT_THROW(other.resume_run(id, 78, 0, "again", "t8"), DbError);
  EXPECT_EQ(other.run(id)->owner_pid, 77);
}

TEST_F(DbLease, AResumeThatFailsChangesNothing) {
  const int64_t done = store_.create_run(make_run("u-done", "SN1", "2024-05-01T10:00:00Z"));
  store_.insert_planned_steps(done, plan());
  store_.finish_run(done, common::RunStatus::completed, "", "t1");
  EXPECT_THROW(store_.resume_run(done, 77, 0, "resumed", "t2"), DbError);
  EXPECT_STREQ(common::to_string(store_.run(done)->status), "completed");
  EXPECT_THROW(store_.resume_run(999, 77, 0, "resumed", "t2"), DbError);
}

}  // namespace
}  // namespace hb::db::test
