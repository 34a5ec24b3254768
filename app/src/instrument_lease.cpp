#include "hb/app/instrument_lease.hpp"

#include <fcntl.h>
#include <sys/file.h>
#include <sys/stat.h>
#include <unistd.h>

#include <cerrno>
#include <cstring>
#include <utility>

namespace hb::app {

namespace {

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

std::string InstrumentLease::file_of(const std::string& db_path) { return db_path + ".bench.lock"; }

std::optional<InstrumentLease> InstrumentLease::try_take(const std::string& db_path,
                                                         const std::string& holder,
                                                         std::string* holder_out) {
  const std::string file = file_of(db_path);
  // A holder removes the file while it still holds it: a lock taken on a file that is no
  // longer the one under the name is taken again on the new one, so two holders never hold
  // two different files of one name.
  for (int attempt = 0; attempt < 10; ++attempt) {
    const int fd = ::open(file.c_str(), O_RDWR | O_CREAT | O_CLOEXEC, 0644);
    if (fd < 0)
      throw common::InputError(file + ": cannot take the bench's lease: " + std::strerror(errno));
    if (::flock(fd, LOCK_EX | LOCK_NB) != 0) {
      const int err = errno;
      if (err != EWOULDBLOCK) {
        ::close(fd);
        throw common::InputError(file + ": cannot take the bench's lease: " + std::strerror(err));
      }
      if (holder_out) *holder_out = read_holder(fd);
      ::close(fd);
      return std::nullopt;
    }
    if (!same_file(fd, file)) {
      ::close(fd);
      continue;
    }
    const std::string text = "pid " + std::to_string(::getpid()) + ": " + holder + "\n";
    // The lock is what counts; the text only helps whoever is refused, so a failed write is
    // no error.
    [[maybe_unused]] const bool written =
        ::ftruncate(fd, 0) == 0 && ::pwrite(fd, text.data(), text.size(), 0) >= 0;
    return InstrumentLease(fd, file);
  }
  throw common::InputError(file + ": cannot take the bench's lease: the file keeps being replaced");
}

InstrumentLease InstrumentLease::take(const std::string& db_path, const std::string& holder) {
  std::string other;
  auto lease = try_take(db_path, holder, &other);
  if (!lease)
    throw InstrumentsBusyError("the bench of " + db_path + " is in use (" +
                               (other.empty() ? std::string("by another process") : other) +
                               "): one run at a time per bench; its lease is " + file_of(db_path));
  return std::move(*lease);
}

InstrumentLease::InstrumentLease(InstrumentLease&& other) noexcept
    : fd_(std::exchange(other.fd_, -1)), file_(std::move(other.file_)) {}

InstrumentLease& InstrumentLease::operator=(InstrumentLease&& other) noexcept {
  if (this != &other) {
    release();
    fd_ = std::exchange(other.fd_, -1);
    file_ = std::move(other.file_);
  }
  return *this;
}

InstrumentLease::~InstrumentLease() { release(); }

void InstrumentLease::release() {
  if (fd_ < 0) return;
  ::unlink(file_.c_str());
  ::close(fd_);
  fd_ = -1;
}

}  // namespace hb::app
