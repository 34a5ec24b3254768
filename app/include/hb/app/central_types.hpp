#pragma once
// The words the application and its central-store module (libhb_central.so) share: what a
// sync did and how the central store failed. Nothing here needs libpq or the rest of the
// application.
#include <cstdint>
#include <stdexcept>
#include <string>
#include <vector>

namespace hb::app {

// The central store failed: unreachable, refused the login, broke mid-way. The command line
// answers it with exit status 3. The message never holds a password.
class CentralStoreError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

struct SyncRefused {
  int64_t run = 0;  // the bench's run id
  std::string uuid;
  std::string why;
};

struct SyncSummary {
  std::string target;  // the URI without its password
  int64_t runs = 0;
  int64_t samples = 0;
  int64_t present = 0;
  std::vector<SyncRefused> refused;
};

}  // namespace hb::app
