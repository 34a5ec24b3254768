// The file lock both leases are made of: one holder per name, even when the file under the
// name is removed and made again while a lock on it is being taken.
#include <gtest/gtest.h>
#include <unistd.h>

#include <filesystem>
#include <fstream>
#include <functional>
#include <optional>
#include <string>
#include <utility>

#include "hb/common/file_lock.hpp"

namespace hb::common {
namespace {

namespace fs = std::filesystem;

class FileLockTest : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ = fs::temp_directory_path() /
           ("hb-file-lock-" + std::to_string(::getpid()) + "-" +
            ::testing::UnitTest::GetInstance()->current_test_info()->name());
    fs::remove_all(dir_);
    fs::create_directories(dir_);
  }
  void TearDown() override { fs::remove_all(dir_); }

  std::string path(const std::string& name = "x.lock") const { return (dir_ / name).string(); }
  static std::string pid_line(const std::string& holder) {
    return "pid " + std::to_string(::getpid()) + ": " + holder;
  }
  // Another holder's release_and_remove as seen from outside: the name now names a new file.
  void replace(const std::string& file) const {
    fs::remove(file);
    std::ofstream(file) << "new\n";
  }

  static FileLock::Options options(bool create, std::function<void()> after_open = {}) {
    FileLock::Options o;
    o.create = create;
    o.after_open = std::move(after_open);
    return o;
  }

  fs::path dir_;
};

TEST_F(FileLockTest, OneHolderAtATimeWhoSaysWhoItIs) {
  auto first = FileLock::try_lock(path());
  ASSERT_EQ(first.outcome, FileLock::Outcome::taken);
  ASSERT_TRUE(first.lock && first.lock->held());
  EXPECT_EQ(first.lock->path(), path());
  first.lock->write_holder("running recipe 'quick'");

  const auto second = FileLock::try_lock(path());
  EXPECT_EQ(second.outcome, FileLock::Outcome::held);
  EXPECT_FALSE(second.lock);
  EXPECT_EQ(second.holder, pid_line("running recipe 'quick'"));

  // Released: the file stays and the next holder takes it.
  first.lock->release();
  EXPECT_FALSE(first.lock->held());
  EXPECT_TRUE(fs::exists(path()));
  auto third = FileLock::try_lock(path());
  ASSERT_EQ(third.outcome, FileLock::Outcome::taken);

  // Moved, it is still held; released and removed, the file is gone.
  FileLock moved = std::move(*third.lock);
  EXPECT_EQ(FileLock::try_lock(path()).outcome, FileLock::Outcome::held);
  moved.release_and_remove();
  moved.release_and_remove();  // idempotent
  EXPECT_FALSE(fs::exists(path()));
  EXPECT_EQ(FileLock::try_lock(path()).outcome, FileLock::Outcome::taken);
}

TEST_F(FileLockTest, WithoutCreateAMissingFileIsMissingAndNotMade) {
  const auto attempt = FileLock::try_lock(path(), options(false));
  EXPECT_EQ(attempt.outcome, FileLock::Outcome::missing);
  EXPECT_FALSE(fs::exists(path()));
}

TEST_F(FileLockTest, AFileThatCannotBeMadeIsAnErrorWithTheSystemsReason) {
  try {
    FileLock::try_lock(path("no-such-folder/x.lock"));
    ADD_FAILURE() << "a lock in a missing folder";
  } catch (const FileLockError& e) {
    EXPECT_EQ(e.step(), FileLockError::Step::open);
    EXPECT_EQ(e.error(), ENOENT);
    EXPECT_STREQ(e.what(), "No such file or directory");
  }
}

// The race the inode check is for: the file is opened, its holder removes it and the name is
// made again, then the lock is granted on the old file. Kept, that lock would be a lease
// nobody can see: the next holder takes the new file and both hold the name.
TEST_F(FileLockTest, AFileReplacedBetweenOpenAndLockIsLockedAgainOnTheNewFile) {
  std::ofstream(path()) << "old\n";
  int opens = 0;
  auto attempt = FileLock::try_lock(path(), options(true, [&] {
                                      if (opens++ == 0) replace(path());
                                    }));
  ASSERT_EQ(attempt.outcome, FileLock::Outcome::taken);
  EXPECT_EQ(opens, 2);  // the lock on the old file was let go and taken again
  // The lock is on the file under the name: nobody else gets it.
  EXPECT_EQ(FileLock::try_lock(path()).outcome, FileLock::Outcome::held);
  attempt.lock->write_holder("the one holder");
  std::ifstream in(path());
  std::string line;
  std::getline(in, line);
  EXPECT_EQ(line, pid_line("the one holder"));
}

TEST_F(FileLockTest, AFileReplacedAndTakenByAnotherHolderMeanwhileIsHeld) {
  auto gone = FileLock::try_lock(path());
  ASSERT_EQ(gone.outcome, FileLock::Outcome::taken);
  std::optional<FileLock> other;
  auto attempt = FileLock::try_lock(path(), options(true, [&] {
                                      if (other) return;
                                      // The old holder finishes, a new one starts.
                                      gone.lock->release_and_remove();
                                      auto next = FileLock::try_lock(path());
                                      ASSERT_EQ(next.outcome, FileLock::Outcome::taken);
                                      next.lock->write_holder("the new holder");
                                      other = std::move(next.lock);
                                    }));
  EXPECT_EQ(attempt.outcome, FileLock::Outcome::held);
  EXPECT_EQ(attempt.holder, pid_line("the new holder"));
  EXPECT_FALSE(attempt.lock);
}

TEST_F(FileLockTest, AFileRemovedBetweenOpenAndLockIsMissingWithoutCreate) {
  auto holder = FileLock::try_lock(path());
  ASSERT_EQ(holder.outcome, FileLock::Outcome::taken);
  const auto attempt =
      FileLock::try_lock(path(), options(false, [&] { holder.lock->release_and_remove(); }));
  EXPECT_EQ(attempt.outcome, FileLock::Outcome::missing);
  EXPECT_FALSE(fs::exists(path()));
}

TEST_F(FileLockTest, ANameThatKeepsNamingNewFilesIsAnError) {
  int opens = 0;
  try {
    FileLock::try_lock(path(), options(true, [&] {
                         ++opens;
                         replace(path());
                       }));
    ADD_FAILURE() << "a lock on a file that is replaced at every attempt";
  } catch (const FileLockError& e) {
    EXPECT_EQ(e.step(), FileLockError::Step::replaced);
    EXPECT_EQ(e.error(), 0);
    EXPECT_STREQ(e.what(), "the file keeps being replaced");
  }
  EXPECT_EQ(opens, 10);
}

}  // namespace
}  // namespace hb::common
