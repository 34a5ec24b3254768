#pragma once
// Taking a run's lease file, private to db/ (the public side is hb/db/lease.hpp).
#include <optional>
#include <string>

#include "hb/common/file_lock.hpp"

namespace hb::db::detail {

struct LockAttempt {
  enum class Outcome { taken, held_elsewhere, missing } outcome;
  std::optional<common::FileLock> lock;  // when taken
};

// An exclusive lock on `file` (common::FileLock: a file replaced meanwhile is locked again
// under its name); creates it when `create`, else reports it missing. Throws
// DbError(operation) for any other failure (permissions, a bad folder).
LockAttempt try_lock(const std::string& file, bool create, const char* operation);

}  // namespace hb::db::detail
