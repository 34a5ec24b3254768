#pragma once
// An exclusive flock(2) on a file of its own: what a lease is made of (the bench's lease,
// hb/app/instrument_lease.hpp, and a run's, hb/db/lease.hpp). The kernel drops the lock with
// its holder, however the holder ends; flock, unlike fcntl locks, conflicts between two opens
// in one process too. Local file systems only.
//
// A holder that is done removes the file while it still holds it, so the name may name a new
// file by the time a lock on the old one is granted: a lock on a file that is no longer the
// one under the name is let go and taken again on the new one, so two holders never hold two
// different files of one name.
#include <functional>
#include <optional>
#include <stdexcept>
#include <string>

namespace hb::common {

// The lock could not be tried. what() is the reason alone ("Permission denied", "the file
// keeps being replaced"): each lease says it in its own words.
class FileLockError : public std::runtime_error {
 public:
  enum class Step {
    open,     // the file cannot be opened or made
    flock,    // flock failed, and not because someone holds the file
    replaced  // the name named a new file at every attempt
  };
  FileLockError(Step step, int error, const std::string& reason)
      : std::runtime_error(reason), step_(step), error_(error) {}
  Step step() const { return step_; }
  int error() const { return error_; }  // errno; 0 for `replaced`

 private:
  Step step_;
  int error_;
};

class FileLock {
 public:
  enum class Outcome {
    taken,
    held,    // by another holder, in this process or another
    missing  // there is no file and `create` was off
  };
  struct Attempt;
  struct Options {
    bool create = true;  // make the file when there is none
    // Called after each open of the file and before the lock is tried on it: a seam for tests,
    // which replace the file in between.
    std::function<void()> after_open;
  };

  // Opens (or makes) `path` and locks it without waiting. Throws FileLockError.
  static Attempt try_lock(const std::string& path, const Options& options);
  static Attempt try_lock(const std::string& path);  // with the default options

  FileLock(FileLock&& other) noexcept;
  FileLock& operator=(FileLock&& other) noexcept;  // releases what this held first
  FileLock(const FileLock&) = delete;
  FileLock& operator=(const FileLock&) = delete;
  // Releases the lock; the file stays.
  ~FileLock();

  const std::string& path() const { return path_; }
  bool held() const { return fd_ >= 0; }
  // Replaces the file's text by "pid <pid>: <holder>", for whoever is refused. The lock is
  // what counts, so a failed write is no error.
  void write_holder(const std::string& holder);
  // Releases the lock; the file stays (a later holder takes it again). Idempotent.
  void release();
  // Removes the file while still holding it, then releases it: whoever opens the name later
  // makes a fresh file, and nobody takes the old one in between. Idempotent.
  void release_and_remove();

 private:
  FileLock(int fd, std::string path) : fd_(fd), path_(std::move(path)) {}
  int fd_ = -1;
  std::string path_;
};

struct FileLock::Attempt {
  Outcome outcome;
  std::optional<FileLock> lock;  // when taken
  std::string holder;            // when held: the holder's line ("" when it wrote none)
};

inline FileLock::Attempt FileLock::try_lock(const std::string& path) {
  return try_lock(path, Options{});
}

}  // namespace hb::common
