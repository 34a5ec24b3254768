#pragma once
// Taking a run's lease file, private to db/ (the public side is hb/db/lease.hpp).
#include <string>

namespace hb::db::detail {

struct LockAttempt {
  enum class Outcome { taken, held_elsewhere, missing } outcome;
  int fd = -1;  // open and locked when taken
};

// flock(LOCK_EX | LOCK_NB) on `file`; creates it when `create`, else reports it missing.
// Throws DbError(operation) for any other failure (permissions, a bad folder).
LockAttempt try_lock(const std::string& file, bool create, const char* operation);

}  // namespace hb::db::detail
