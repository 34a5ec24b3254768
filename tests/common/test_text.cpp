// Durations as the terminal's progress bar and the run's estimate of lab time show them;
// paragraphs and tables laid out for a terminal's width; the nearest word to a typo.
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

TEST(DisplayWidth, CountsCodePointsAndSkipsEscapes) {
  EXPECT_EQ(display_width("abc"), 3u);
  EXPECT_EQ(display_width("1σ √Hz"), 6u);
  EXPECT_EQ(display_width("\r\033[K[##]"), 4u);
  EXPECT_EQ(truncate_to_width("paper-no-b", 6), "paper…");
  EXPECT_EQ(truncate_to_width("σσσ", 3), "σσσ");
}

TEST(WrapText, NoLineIsWiderThanAsked) {
  const std::string text =
      "zero-field noise (2.32, 2.92, 2.80) nT/√Hz (white), drift (47.53, 30.72, 60.54) nT/min "
      "within a session; Allan deviation - nT and /a/path/much/longer/than/the/line/itself/x.pdf";
  const std::string wrapped = wrap_text(text, 30, "  ", "    ");
  std::size_t start = 0, lines = 0;
  for (std::size_t end; (end = wrapped.find('\n', start)) != std::string::npos; start = end + 1) {
    EXPECT_LE(display_width(wrapped.substr(start, end - start)), 30u) << wrapped;
    ++lines;
  }
  EXPECT_GT(lines, 4u);
  EXPECT_EQ(wrapped.rfind("  zero-field", 0), 0u);
  EXPECT_EQ(wrap_text("short", 80, "", "  "), "short\n");
}

TEST(FormatTable, ColumnsUnderHeadersAndWithinTheWidth) {
  const std::vector<TextColumn> cols = {{"#", true}, {"name", false, true}, {"value", true}};
  const std::vector<std::vector<std::string>> rows = {{"1", "alpha", "10"},
                                                      {"12", "a much longer name", "7"}};
  EXPECT_EQ(format_table(cols, rows, 80),
            " #  name                value\n"
            " 1  alpha                  10\n"
            "12  a much longer name      7\n");
  // Too narrow: the free text is cut first.
  const std::string cut = format_table(cols, rows, 20);
  EXPECT_NE(cut.find("…"), std::string::npos) << cut;
  // Narrower still: the last column goes on below, after the first one again.
  const std::string split = format_table(cols, rows, 12);
  EXPECT_NE(split.find("\n\n #  value"), std::string::npos) << split;
  for (std::size_t start = 0, end; (end = split.find('\n', start)) != std::string::npos;
       start = end + 1)
    EXPECT_LE(display_width(split.substr(start, end - start)), 12u) << split;
}

TEST(Nearest, ASlipOfACharacterOrTwoButNotAnotherWord) {
  const std::vector<std::string> keys = {"vectors_nT", "samples", "limit_per_axis_nT"};
  EXPECT_EQ(nearest("limit_per_axis_n", keys), "limit_per_axis_nT");
  EXPECT_EQ(nearest("smaples", keys), "samples");
  EXPECT_EQ(nearest("colour", keys), "");
}

}  // namespace
}  // namespace hb::common

namespace hb::common {
namespace {

TEST(UnsafeText, RefusesControlSeparatorAndBidiCharactersAndWhatIsNotUtf8) {
  EXPECT_EQ(unsafe_text("SN-4711 Zoë 日本"), "");
  EXPECT_EQ(unsafe_text(""), "");
  EXPECT_NE(unsafe_text("SN\n1").find("U+000A, a control character"), std::string::npos);
  EXPECT_NE(unsafe_text("SN\x7f").find("U+007F"), std::string::npos);
  EXPECT_NE(unsafe_text("SN\xC2\x85").find("U+0085, a control character"), std::string::npos);
  EXPECT_NE(unsafe_text("SN\xE2\x80\xA8").find("U+2028, a line or paragraph separator"),
            std::string::npos);
  EXPECT_NE(unsafe_text("SN\xE2\x80\xAE").find("U+202E, a bidirectional control"),
            std::string::npos);
  EXPECT_NE(unsafe_text("SN\xE2\x81\xA6").find("U+2066"), std::string::npos);
  EXPECT_EQ(unsafe_text("SN\xFF"), "it is not UTF-8 text");
  EXPECT_EQ(unsafe_text("SN\xC0\x8A"), "it is not UTF-8 text");      // an overlong newline
  EXPECT_EQ(unsafe_text("SN\xE2\x80"), "it is not UTF-8 text");      // cut short
  EXPECT_EQ(unsafe_text("SN\xED\xA0\x80"), "it is not UTF-8 text");  // a surrogate
}

}  // namespace
}  // namespace hb::common
