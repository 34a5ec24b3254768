#pragma once
// Text the program shows people, written the same wherever it is shown: the terminal's
// progress bar, the run's estimate of lab time.
#include <string>

namespace hb::common {

// A duration in whole seconds, rounded: "42s", "3m07s", "1h02m05s"; negative is "0s".
std::string format_duration(double seconds);

}  // namespace hb::common
