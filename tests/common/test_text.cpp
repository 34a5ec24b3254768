// Durations as the terminal's progress bar and the run's estimate of lab time show them.
#include <gtest/gtest.h>

#include "hb/common/text.hpp"

namespace hb::common {
namespace {

TEST(FormatDuration, RoundsToWholeSecondsAndPadsMinutesAndSeconds) {
  EXPECT_EQ(format_duration(0.0), "0s");
  EXPECT_EQ(format_duration(42.4), "42s");
  EXPECT_EQ(format_duration(59.5), "1m00s");
  EXPECT_EQ(format_duration(187.0), "3m07s");
  EXPECT_EQ(format_duration(3599.4), "59m59s");
  EXPECT_EQ(format_duration(3600.0), "1h00m00s");
  EXPECT_EQ(format_duration(3725.0), "1h02m05s");
  EXPECT_EQ(format_duration(36.0 * 3600.0 + 1.0), "36h00m01s");
}

TEST(FormatDuration, ANegativeDurationIsZero) { EXPECT_EQ(format_duration(-12.0), "0s"); }

}  // namespace
}  // namespace hb::common
