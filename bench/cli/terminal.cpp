#include "terminal.hpp"

#include <sys/ioctl.h>
#include <unistd.h>

#include <cstdlib>
#include <string_view>

#include "hb/common/text.hpp"

namespace hb::cli {

std::optional<std::size_t> output_width(int fd) {
  if (const char* columns = std::getenv("COLUMNS")) {
    char* end = nullptr;
    const long n = std::strtol(columns, &end, 10);
    if (end != columns && *end == '\0' && n > 0) return static_cast<std::size_t>(n);
  }
  if (isatty(fd) == 0) return std::nullopt;
  winsize ws{};
  if (ioctl(fd, TIOCGWINSZ, &ws) == 0 && ws.ws_col > 0) return ws.ws_col;
  return 80;
}

std::size_t layout_width(int fd) { return output_width(fd).value_or(80); }

WrappedLines::~WrappedLines() {
  if (!line_.empty()) line_ += '\n';
  pass_on();
}

WrappedLines::int_type WrappedLines::overflow(int_type c) {
  if (traits_type::eq_int_type(c, traits_type::eof())) return traits_type::not_eof(c);
  line_ += traits_type::to_char_type(c);
  if (line_.back() == '\n') pass_on();
  return c;
}

std::streamsize WrappedLines::xsputn(const char* s, std::streamsize n) {
  const std::string_view text(s, static_cast<std::size_t>(n));
  for (std::size_t start = 0; start < text.size();) {
    const std::size_t end = text.find('\n', start);
    if (end == std::string_view::npos) {
      line_ += text.substr(start);
      break;
    }
    line_ += text.substr(start, end - start + 1);
    pass_on();
    start = end + 1;
  }
  return n;
}

int WrappedLines::sync() {
  to_.flush();
  return to_ ? 0 : -1;
}

void WrappedLines::pass_on() {
  // Every complete line, each within the width; a partial one waits for its end.
  std::size_t start = 0;
  for (std::size_t end; (end = line_.find('\n', start)) != std::string::npos; start = end + 1) {
    const std::string line = line_.substr(start, end - start);
    if (common::display_width(line) <= width_) {
      to_ << line << '\n';
      continue;
    }
    const std::string indent = line.substr(0, line.find_first_not_of(' '));
    to_ << common::wrap_text(std::string_view(line).substr(indent.size()), width_, indent,
                             indent + "  ");
  }
  line_.erase(0, start);
}

}  // namespace hb::cli
