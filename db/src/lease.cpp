#include "hb/db/lease.hpp"

#include <utility>

#include "hb/db/store.hpp"
#include "lease_lock.hpp"

namespace hb::db {

RunLease::RunLease(RunLease&& other) noexcept = default;
RunLease& RunLease::operator=(RunLease&& other) noexcept = default;
RunLease::~RunLease() = default;

void RunLease::release_and_remove() {
  // Unlinked while still locked: whoever opens the name later gets a fresh file, and nobody
  // can take the old one in between and mistake the run for abandoned.
  lock_.release_and_remove();
}

namespace detail {

LockAttempt try_lock(const std::string& file, bool create, const char* operation) {
  try {
    common::FileLock::Options options;
    options.create = create;
    auto attempt = common::FileLock::try_lock(file, options);
    if (attempt.outcome == common::FileLock::Outcome::taken)
      return {LockAttempt::Outcome::taken, std::move(attempt.lock)};
    return {attempt.outcome == common::FileLock::Outcome::held
                ? LockAttempt::Outcome::held_elsewhere
                : LockAttempt::Outcome::missing,
            std::nullopt};
  } catch (const common::FileLockError& e) {
    const std::string step = e.step() == common::FileLockError::Step::flock ? "flock: " : "";
    throw DbError(operation, file + ": " + step + e.what());
  }
}

}  // namespace detail
}  // namespace hb::db
