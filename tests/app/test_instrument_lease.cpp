// One user of a bench at a time: the bench lease beside the database, as run_recipe takes it.
#include <gtest/gtest.h>

#include <filesystem>

#include "hb/app/instrument_lease.hpp"
#include "run_fixture.hpp"

namespace hb::test {
namespace {

class BenchLeaseTest : public RunFixtureTest {};

TEST_F(BenchLeaseTest, IsHeldByOneHolderAtATimeAndSaysWhoHoldsIt) {
  auto first = InstrumentLease::take(db_path(), "running recipe 'quick'");
  EXPECT_TRUE(std::filesystem::exists(InstrumentLease::file_of(db_path())));
  std::string holder;
  EXPECT_FALSE(InstrumentLease::try_take(db_path(), "watching", &holder));
  EXPECT_EQ(holder, "pid " + std::to_string(::getpid()) + ": running recipe 'quick'");
  try {
    InstrumentLease::take(db_path(), "another run");
    ADD_FAILURE() << "a second holder got the lease";
  } catch (const InstrumentsBusyError& e) {
    EXPECT_NE(std::string(e.what()).find("is in use (pid "), std::string::npos) << e.what();
    EXPECT_NE(std::string(e.what()).find("running recipe 'quick'"), std::string::npos) << e.what();
  }
  {
    const InstrumentLease moved = std::move(first);
    EXPECT_FALSE(InstrumentLease::try_take(db_path(), "watching"));
  }
  // Released, and its file gone: the next holder takes it at once.
  EXPECT_FALSE(std::filesystem::exists(InstrumentLease::file_of(db_path())));
  EXPECT_TRUE(InstrumentLease::try_take(db_path(), "watching"));
}

TEST_F(BenchLeaseTest, ARunIsRefusedWhileAnotherHoldsTheBenchAndStoresNothing) {
  auto store = open_store(db_path());
  {
    const auto held = InstrumentLease::take(db_path(), "bench serve: watching the bench");
    EXPECT_THROW(run(store, "quick.json"), InstrumentsBusyError);
    EXPECT_TRUE(store.runs().empty());
  }
  const RunEnd end = run(store, "quick.json");
  EXPECT_STREQ(common::to_string(end.status), "completed");
  // The run gave the bench back.
  EXPECT_TRUE(InstrumentLease::try_take(db_path(), "watching"));
}

}  // namespace
}  // namespace hb::test
