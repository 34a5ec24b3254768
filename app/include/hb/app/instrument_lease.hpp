#pragma once
// One user of a bench at a time. The run lease (hb/db/lease.hpp) tells a live run from a dead
// one; it is per run, so two runs of one bench would not see each other and would both drive
// the coils and read the sensor. The bench lease is an exclusive flock(2) (a common::FileLock)
// on `<db>.bench.lock` beside the bench's database, held by whoever talks to its instruments: a run
// (`bench run`, `bench resume`, a run of the station) from before it opens them until after they
// are closed, and the station while it watches an idle bench. The kernel drops the lock with its
// holder, however it ends.
#include <optional>
#include <string>
#include <utility>

#include "hb/common/errors.hpp"
#include "hb/common/file_lock.hpp"

namespace hb::app {

// The bench is in use by another holder: the message says who ("pid 4711: running recipe
// 'quick'"). An InputError, so the command line refuses with exit status 2 before anything
// moves; the station answers 409.
class InstrumentsBusyError : public common::InputError {
 public:
  using common::InputError::InputError;
};

class InstrumentLease {
 public:
  // Takes the lease of the bench whose database is `db_path`, writing `holder` into the file
  // for whoever is refused. InstrumentsBusyError when it is held; InputError when the file cannot
  // be made.
  static InstrumentLease take(const std::string& db_path, const std::string& holder);
  // The same, but nullopt when it is held (`holder_out`, when given, says by whom).
  static std::optional<InstrumentLease> try_take(const std::string& db_path,
                                                 const std::string& holder,
                                                 std::string* holder_out = nullptr);

  InstrumentLease(InstrumentLease&& other) noexcept;
  InstrumentLease& operator=(InstrumentLease&& other) noexcept;
  InstrumentLease(const InstrumentLease&) = delete;
  InstrumentLease& operator=(const InstrumentLease&) = delete;
  // Removes the file while it still holds it, then releases it.
  ~InstrumentLease();

  static std::string file_of(const std::string& db_path);  // <db>.bench.lock

 private:
  explicit InstrumentLease(common::FileLock lock) : lock_(std::move(lock)) {}
  void release();
  common::FileLock lock_;
};

}  // namespace hb::app
