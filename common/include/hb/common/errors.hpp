#pragma once
// The bench application's refusals. Instrument failures are instruments::InstrumentError and
// store failures db::DbError; these are for what a person asked for or gave: a file, a field,
// a run. The command line answers InputError with exit status 2, the station with HTTP 400
// (NotFoundError: 404).
#include <stdexcept>

namespace hb::common {

// Bad input: what is wrong and where ("bench.json: power: must be ...").
class InputError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

// A run, serial, recipe or fit that does not exist.
class NotFoundError : public InputError {
 public:
  using InputError::InputError;
};

}  // namespace hb::common
