#pragma once
// The hold a live process has on a run it is running (docs/storage.md: a run
// whose process died is found `interrupted`). It is an exclusive flock(2) on a side file: the
// kernel drops it when the holder dies, however it dies (kill -9, a crash), so a lock anyone
// can take means the owner is gone; a pid alone could have been reused, and a time-based lease
// would guess. flock, unlike fcntl locks, conflicts between two opens in one process too, so
// the rule holds inside a test process. Local file systems only. The lock is a
// common::FileLock: one taken on a lease file that was removed and made again meanwhile is
// taken again on the new file.
#include <string>
#include <utility>

#include "hb/common/file_lock.hpp"

namespace hb::db {

class RunLease {
 public:
  RunLease(RunLease&& other) noexcept;
  RunLease& operator=(RunLease&& other) noexcept;
  RunLease(const RunLease&) = delete;
  RunLease& operator=(const RunLease&) = delete;
  // Releases the lock; the file stays (a later holder takes it again).
  ~RunLease();

  const std::string& file() const { return lock_.path(); }
  // Removes the file, then releases the lock: for when the run's status no longer reads
  // `running`, so nobody needs the file again. Idempotent.
  void release_and_remove();

 private:
  friend class Store;
  explicit RunLease(common::FileLock lock) : lock_(std::move(lock)) {}

  common::FileLock lock_;
};

}  // namespace hb::db
