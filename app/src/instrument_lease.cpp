#include "hb/app/instrument_lease.hpp"

#include <utility>

namespace hb::app {

namespace {

[[noreturn]] void cannot_take(const std::string& file, const common::FileLockError& e) {
  throw common::InputError(file + ": cannot take the bench's lease: " + e.what());
}

}  // namespace

std::string InstrumentLease::file_of(const std::string& db_path) { return db_path + ".bench.lock"; }

std::optional<InstrumentLease> InstrumentLease::try_take(const std::string& db_path,
                                                         const std::string& holder,
                                                         std::string* holder_out) {
  const std::string file = file_of(db_path);
  // A holder removes the file while it still holds it; FileLock takes a lock granted on a
  // file no longer under the name again on the new one, so two holders never hold two
  // different files of one name.
  try {
    auto attempt = common::FileLock::try_lock(file);
    if (attempt.outcome != common::FileLock::Outcome::taken) {
      if (holder_out) *holder_out = attempt.holder;
      return std::nullopt;
    }
    attempt.lock->write_holder(holder);
    return InstrumentLease(std::move(*attempt.lock));
  } catch (const common::FileLockError& e) {
    cannot_take(file, e);
  }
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

InstrumentLease::InstrumentLease(InstrumentLease&& other) noexcept = default;

InstrumentLease& InstrumentLease::operator=(InstrumentLease&& other) noexcept {
  if (this != &other) {
    release();
    lock_ = std::move(other.lock_);
  }
  return *this;
}

InstrumentLease::~InstrumentLease() { release(); }

void InstrumentLease::release() { lock_.release_and_remove(); }

}  // namespace hb::app
