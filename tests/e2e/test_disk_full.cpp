// A run whose database disk fills up: the bench is made safe, the run is interrupted with what
// it recorded kept, the message says how to resume it, the read-only commands still read the
// database on the full disk, and the run resumes once there is room (docs/storage.md). The
// disk is a small tmpfs mounted for the test, so it needs root; it is skipped otherwise.
#include <signal.h>
#include <sys/mount.h>
#include <sys/wait.h>
#include <unistd.h>

#include <chrono>
#include <fstream>
#include <thread>

#include <sqlite3.h>

#include "e2e_support.hpp"

namespace hb::e2e {
namespace {

long long samples_in(const std::filesystem::path& db) {
  sqlite3* h = nullptr;
  long long n = -1;
  if (sqlite3_open_v2(db.c_str(), &h, SQLITE_OPEN_READONLY, nullptr) == SQLITE_OK) {
    sqlite3_busy_timeout(h, 1000);
    sqlite3_stmt* st = nullptr;
    if (sqlite3_prepare_v2(h, "SELECT count(*) FROM samples", -1, &st, nullptr) == SQLITE_OK &&
        sqlite3_step(st) == SQLITE_ROW)
      n = sqlite3_column_int64(st, 0);
    sqlite3_finalize(st);
  }
  sqlite3_close(h);
  return n;
}

class DiskFull : public BenchTest {
 protected:
  void SetUp() override {
    BenchTest::SetUp();
    disk_ = dir_ / "disk";
    std::filesystem::create_directories(disk_);
    if (geteuid() != 0 || mount("tmpfs", disk_.c_str(), "tmpfs", 0, "size=2m") != 0)
      GTEST_SKIP() << "needs root to mount a small tmpfs";
    mounted_ = true;
  }
  void TearDown() override {
    if (mounted_) umount2(disk_.c_str(), MNT_DETACH);
    BenchTest::TearDown();
  }
  // Writes zeros until the disk has no room left.
  void fill() {
    std::ofstream out(disk_ / "fill", std::ios::binary);
    const std::string block(4096, '\0');
    while (out.write(block.data(), block.size()) && out.flush()) {
    }
  }
  std::filesystem::path disk_;
  bool mounted_ = false;
};

TEST_F(DiskFull, TheRunStopsSafelyKeepsItsDataAndResumesOnceThereIsRoom) {
  const std::string db = (disk_ / "bench.db").string();
  // Paced, so the disk fills while it measures.
  const std::string cmd = "cd " + quote(dir_.string()) + " && exec " + quote(HB_BENCH_EXE) +
                          " run " + quote(repo("recipes/quick.json")) + " --db " + quote(db) +
                          " --serial SN-1 --yes --quiet --sim-speed 5 --report-dir reports "
                          ">run.out 2>run.err";
  const pid_t pid = fork();
  if (pid == 0) {
    execl("/bin/sh", "sh", "-c", cmd.c_str(), static_cast<char*>(nullptr));
    _exit(127);
  }
  for (int i = 0; i < 2000 && samples_in(db) < 30; ++i)
    std::this_thread::sleep_for(std::chrono::milliseconds(5));
  fill();
  int status = 0;
  waitpid(pid, &status, 0);
  const std::string err = slurp(dir_ / "run.err");
  EXPECT_EQ(WIFEXITED(status) ? WEXITSTATUS(status) : -1, 3) << err;
  EXPECT_NE(err.find("the disk holding"), std::string::npos) << err;
  EXPECT_NE(err.find("is full"), std::string::npos) << err;
  EXPECT_NE(err.find("made safe"), std::string::npos) << err;
  EXPECT_NE(err.find("recorded so far is kept"), std::string::npos) << err;
  EXPECT_NE(err.find("bench resume 1 --db " + db), std::string::npos) << err;

  // On the full disk the run is listed and shown all the same.
  const auto runs = bench("runs --db " + quote(db));
  EXPECT_EQ(runs.exit_code, 0) << runs.err;
  EXPECT_NE(runs.out.find("SN-1"), std::string::npos) << runs.out;
  const auto show = bench("show 1 --db " + quote(db));
  EXPECT_EQ(show.exit_code, 0) << show.err;
  EXPECT_NE(show.out.find("run 1 ("), std::string::npos) << show.out;

  // With room again, the run continues where it stopped and completes.
  std::filesystem::remove(disk_ / "fill");
  const auto resumed = bench("resume 1 --db " + quote(db) + " --yes --quiet --report-dir reports");
  EXPECT_EQ(resumed.exit_code, 0) << resumed.err;
  const auto after = bench("show 1 --db " + quote(db));
  EXPECT_NE(after.out.find("completed"), std::string::npos) << after.out;
}

}  // namespace
}  // namespace hb::e2e
