#include "hb/db/lease.hpp"

#include <fcntl.h>
#include <sys/file.h>
#include <unistd.h>

#include <cerrno>
#include <cstring>
#include <utility>

#include "hb/db/store.hpp"
#include "lease_lock.hpp"

namespace hb::db {

RunLease::RunLease(RunLease&& other) noexcept
    : fd_(std::exchange(other.fd_, -1)), file_(std::move(other.file_)) {}

RunLease& RunLease::operator=(RunLease&& other) noexcept {
  if (this != &other) {
    close_fd();
    fd_ = std::exchange(other.fd_, -1);
    file_ = std::move(other.file_);
  }
  return *this;
}

RunLease::~RunLease() { close_fd(); }

void RunLease::close_fd() {
  if (fd_ >= 0) ::close(fd_);
  fd_ = -1;
}

void RunLease::release_and_remove() {
  // Unlinked while still locked: whoever opens the name later gets a fresh file, and nobody
  // can take the old one in between and mistake the run for abandoned.
  if (fd_ >= 0) ::unlink(file_.c_str());
  close_fd();
}

namespace detail {

LockAttempt try_lock(const std::string& file, bool create, const char* operation) {
  const int flags = O_RDWR | O_CLOEXEC | (create ? O_CREAT : 0);
  const int fd = ::open(file.c_str(), flags, 0644);
  if (fd < 0) {
    if (errno == ENOENT && !create) return {LockAttempt::Outcome::missing};
    throw DbError(operation, file + ": " + std::strerror(errno));
  }
  if (::flock(fd, LOCK_EX | LOCK_NB) != 0) {
    const int err = errno;
    ::close(fd);
    if (err == EWOULDBLOCK) return {LockAttempt::Outcome::held_elsewhere};
    throw DbError(operation, file + ": flock: " + std::strerror(err));
  }
  return {LockAttempt::Outcome::taken, fd};
}

}  // namespace detail
}  // namespace hb::db
