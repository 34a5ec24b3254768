#pragma once
// The software's identity, stored with every run and fit and printed by `bench --version`.
#include <string>

namespace hb::common {

// "0.1.0".
const char* version();
// The git commit the program was built from ("3f2a9c1", "3f2a9c1-dirty"), or "unknown".
const char* commit();
// "bench (helmholtz-bench) 0.1.0, commit 3f2a9c1".
std::string version_text();
// "0.1.0+3f2a9c1": what runs and fits store as their software version.
std::string software_identity();

}  // namespace hb::common
