#pragma once
// Errors the bench program maps to exit status 2 (bad input or usage).
#include <stdexcept>

namespace hb::bench {

class UsageError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

// Exit statuses (product.md "When a run completes").
enum ExitCode : int { kPassed = 0, kValidationFailed = 1, kBadInput = 2, kFault = 3 };

}  // namespace hb::bench
