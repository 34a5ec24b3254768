#include "progress_display.hpp"

#include <unistd.h>

#include <cmath>

#include <fmt/format.h>

#include "hb/common/text.hpp"

namespace hb::cli {

ProgressDisplay::ProgressDisplay(std::FILE* out, bool quiet)
    : out_(out), tty_(isatty(fileno(out)) != 0), quiet_(quiet) {}

void ProgressDisplay::event(common::EventKind kind, const std::string& message) {
  note(std::string(common::to_string(kind)) + ": " + message);
}

void ProgressDisplay::progress(const sequencer::Progress& p) {
  if (quiet_) return;
  const int pct = static_cast<int>(std::floor(p.fraction * 100.0));
  if (tty_) {
    constexpr int kWidth = 24;
    const int filled = static_cast<int>(p.fraction * kWidth);
    std::string bar(static_cast<std::size_t>(filled), '#');
    bar.resize(kWidth, '.');
    fmt::print(out_, "\r\033[K[{}] {:3}%  step {}/{}  {}  ETA {}", bar, pct,
               std::min(p.step_index + 1, p.step_count), p.step_count, p.label,
               common::format_duration(p.eta_s));
    std::fflush(out_);
    bar_shown_ = true;
  } else if (p.step_index != last_step_) {
    fmt::print(out_, "[{:3}%] step {}/{}: {} (ETA {})\n", pct,
               std::min(p.step_index + 1, p.step_count), p.step_count, p.label,
               common::format_duration(p.eta_s));
    last_step_ = p.step_index;
  }
}

void ProgressDisplay::note(const std::string& line) {
  if (bar_shown_) {
    fmt::print(out_, "\r\033[K");
    bar_shown_ = false;
  }
  fmt::print(out_, "{}\n", line);
}

void ProgressDisplay::finish() {
  if (bar_shown_) fmt::print(out_, "\n");
  bar_shown_ = false;
}

}  // namespace hb::cli
