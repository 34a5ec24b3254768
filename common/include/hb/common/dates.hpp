#pragma once
// Calendar days of the ISO 8601 dates and times the bench writes and reads ("2026-12-18",
// "2026-12-18T21:15:26.123Z"): due dates, a reference's age, how long a check standard went
// unrun. One parser and one formatter, so every part counts days the same way.
#include <chrono>
#include <optional>
#include <string>

namespace hb::common {

// The day an ISO date or date-time starts with; nullopt when it starts with no valid date.
std::optional<std::chrono::sys_days> iso_day(const std::string& iso);
// "YYYY-MM-DD".
std::string iso_date(std::chrono::sys_days day);

}  // namespace hb::common
