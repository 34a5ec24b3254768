// A technician's sqlite3 session beside a running bench must never make a write fail.
#include <gtest/gtest.h>

#include <chrono>
#include <future>
#include <thread>

#include "db_fixture.hpp"

namespace hb::db::test {
namespace {

using Clock = std::chrono::steady_clock;

double seconds_since(Clock::time_point t0) {
  return std::chrono::duration<double>(Clock::now() - t0).count();
}

class DbConcurrency : public ::testing::Test {
 protected:
  void SetUp() override {
    run_ = store_.create_run(make_run("u-1", "SN1", "2024-05-01T10:00:00Z"));
    store_.insert_planned_steps(run_, {make_dwell(0, 0.0, 20), make_dwell(1, 10.0, 20)});
    store_.start_step(run_, 0, Vec3{0, 0, 0}, "2024-05-01T10:00:01Z");
  }

  TempDir dir_;
  std::string path_ = dir_.file("bench.db");
  Store store_ = Store::open(path_);
  int64_t run_ = 0;
};

TEST_F(DbConcurrency, AnOpenReadTransactionNeitherBlocksNorFailsTheWriter) {
  store_.append_samples(run_, 0, make_samples(0, 5));
  RawDb reader(path_);
  ASSERT_EQ(reader.exec("BEGIN"), SQLITE_OK);
  ASSERT_EQ(reader.integer("SELECT count(*) FROM samples"), 5);  // the snapshot starts here

  const auto t0 = Clock::now();
  store_.append_samples(run_, 0, make_samples(5, 5));
  store_.complete_step(run_, 0, make_samples(10, 10), Vec3{0, 0, 0}, "2024-05-01T10:00:02Z");
  store_.start_step(run_, 1, Vec3{0, 0, 0}, "2024-05-01T10:00:03Z");
  // Well below the 5 s busy timeout: the writer never waited for the reader.
  EXPECT_LT(seconds_since(t0), 1.0);

  EXPECT_EQ(reader.integer("SELECT count(*) FROM samples"), 5);
  ASSERT_EQ(reader.exec("COMMIT"), SQLITE_OK);
  EXPECT_EQ(reader.integer("SELECT count(*) FROM samples"), 20);
  EXPECT_EQ(reader.text("SELECT status FROM steps WHERE idx = 0"), "completed");

  // A second Store on the same file reads what the first committed.
  Store second = Store::open(path_);
  EXPECT_EQ(second.count_samples(run_, false), 20);
  EXPECT_STREQ(common::to_string(second.steps(run_)[1].status), "running");
}

TEST_F(DbConcurrency, AWriteWaitsForABriefForeignWriteLockInsteadOfFailing) {
  std::promise<void> locked;
  std::thread holder([&] {
    RawDb other(path_);
    other.exec("BEGIN IMMEDIATE");
    locked.set_value();
    std::this_thread::sleep_for(std::chrono::milliseconds(300));
    other.exec("COMMIT");
  });
  locked.get_future().wait();

  const auto t0 = Clock::now();
  EXPECT_NO_THROW(store_.append_samples(run_, 0, make_samples(0, 5)));
  const double waited_s = seconds_since(t0);
  holder.join();

  EXPECT_GT(waited_s, 0.2);  // it did meet the lock
  EXPECT_EQ(store_.count_samples(run_, false), 5);
}

}  // namespace
}  // namespace hb::db::test
