#pragma once
// The width of the terminal the output is read on, and a stream that keeps every line within
// it: an 80-column terminal wraps a longer line itself, and a redrawn progress line that
// wrapped leaves a copy of itself behind at every redraw.
#include <cstddef>
#include <optional>
#include <ostream>
#include <streambuf>
#include <string>

namespace hb::cli {

// The width lines written to `fd` are kept within: $COLUMNS when it is set to a number (the
// user's say, and what a test sets), else the terminal's own (TIOCGWINSZ) when `fd` is one,
// 80 when a terminal does not say; none for a file or a pipe, whose lines are records that
// grep must find whole.
std::optional<std::size_t> output_width(int fd);
// What tables written to `fd` are laid out for: output_width(fd), else 80, so a file gets the
// layout an 80-column terminal does.
std::size_t layout_width(int fd);

// Lines written through it go on to `to`, each longer than `width` (none: no limit) broken at
// spaces, its
// continuation lines two spaces further in than the line. Whole lines only: a line is passed
// on when its '\n' comes (or at destruction).
class WrappedLines final : public std::streambuf {
 public:
  WrappedLines(std::ostream& to, std::optional<std::size_t> width)
      : to_(to), width_(width.value_or(std::string::npos)) {}
  ~WrappedLines() override;
  WrappedLines(const WrappedLines&) = delete;
  WrappedLines& operator=(const WrappedLines&) = delete;

 protected:
  int_type overflow(int_type c) override;
  std::streamsize xsputn(const char* s, std::streamsize n) override;
  int sync() override;

 private:
  void pass_on();

  std::ostream& to_;
  std::size_t width_;
  std::string line_;
};

}  // namespace hb::cli
