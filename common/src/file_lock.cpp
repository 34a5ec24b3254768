#include "hb/common/file_lock.hpp"

#include <fcntl.h>
#include <sys/file.h>
#include <sys/stat.h>
#include <unistd.h>

#include <cerrno>
#include <cstring>
#include <utility>

namespace hb::common {

namespace {

// A name that keeps naming new files is someone's bug, not a race to wait out.
constexpr int kAttempts = 10;

std::string read_holder(int fd) {
  char buf[256];
  const auto n = ::pread(fd, buf, sizeof buf - 1, 0);
  if (n <= 0) return "";
  std::string s(buf, static_cast<std::size_t>(n));
  while (!s.empty() && (s.back() == '\n' || s.back() == '\0')) s.pop_back();
  return s;
}

bool same_file(int fd, const std::string& path) {
  struct stat a {};
  struct stat b {};
  return ::fstat(fd, &a) == 0 && ::stat(path.c_str(), &b) == 0 && a.st_dev == b.st_dev &&
         a.st_ino == b.st_ino;
}

}  // namespace

FileLock::Attempt FileLock::try_lock(const std::string& path, const Options& options) {
  const int flags = O_RDWR | O_CLOEXEC | (options.create ? O_CREAT : 0);
  for (int attempt = 0; attempt < kAttempts; ++attempt) {
    const int fd = ::open(path.c_str(), flags, 0644);
    if (fd < 0) {
      const int err = errno;
      if (err == ENOENT && !options.create) return {Outcome::missing, std::nullopt, ""};
      throw FileLockError(FileLockError::Step::open, err, std::strerror(err));
    }
    if (options.after_open) options.after_open();
    if (::flock(fd, LOCK_EX | LOCK_NB) != 0) {
      const int err = errno;
      if (err != EWOULDBLOCK) {
        ::close(fd);
        throw FileLockError(FileLockError::Step::flock, err, std::strerror(err));
      }
      std::string holder = read_holder(fd);
      ::close(fd);
      return {Outcome::held, std::nullopt, std::move(holder)};
    }
    if (!same_file(fd, path)) {
      // Removed (and perhaps made again) between the open and the lock: the lock is on a
      // file nobody else will ever open by the name.
      ::close(fd);
      continue;
    }
    return {Outcome::taken, FileLock(fd, path), ""};
  }
  throw FileLockError(FileLockError::Step::replaced, 0, "the file keeps being replaced");
}

FileLock::FileLock(FileLock&& other) noexcept
    : fd_(std::exchange(other.fd_, -1)), path_(std::move(other.path_)) {}

FileLock& FileLock::operator=(FileLock&& other) noexcept {
  if (this != &other) {
    release();
    fd_ = std::exchange(other.fd_, -1);
    path_ = std::move(other.path_);
  }
  return *this;
}

FileLock::~FileLock() { release(); }

void FileLock::write_holder(const std::string& holder) {
  if (fd_ < 0) return;
  const std::string text = "pid " + std::to_string(::getpid()) + ": " + holder + "\n";
  [[maybe_unused]] const bool written =
      ::ftruncate(fd_, 0) == 0 && ::pwrite(fd_, text.data(), text.size(), 0) >= 0;
}

void FileLock::release() {
  if (fd_ >= 0) ::close(fd_);
  fd_ = -1;
}

void FileLock::release_and_remove() {
  if (fd_ >= 0) ::unlink(path_.c_str());
  release();
}

}  // namespace hb::common
