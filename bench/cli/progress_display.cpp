#include "progress_display.hpp"

#include <unistd.h>

#include <cmath>

#include <fmt/format.h>

#include "hb/common/text.hpp"

namespace hb::cli {

ProgressDisplay::ProgressDisplay(std::FILE* out, bool quiet, std::size_t width)
    : out_(out), tty_(isatty(fileno(out)) != 0), quiet_(quiet), width_(width) {}

void ProgressDisplay::event(common::EventKind kind, const std::string& message) {
  note(std::string(common::to_string(kind)) + ": " + message);
}

std::string ProgressDisplay::bar_line(const sequencer::Progress& p, std::size_t width) {
  const int pct = static_cast<int>(std::floor(p.fraction * 100.0));
  const std::string counts =
      fmt::format("{:3}%  step {}/{}", pct, std::min(p.step_index + 1, p.step_count), p.step_count);
  const std::string eta = "ETA " + common::format_duration(p.eta_s);
  auto bar = [&](std::size_t cells) {
    std::string b(static_cast<std::size_t>(p.fraction * static_cast<double>(cells)), '#');
    b.resize(cells, '.');
    return "[" + b + "] ";
  };
  auto line = [&](std::size_t cells, const std::string& label) {
    return (cells > 0 ? bar(cells) : "") + counts + "  " + (label.empty() ? "" : label + "  ") +
           eta;
  };
  constexpr std::size_t kBar = 24, kShortestBar = 8, kShortestLabel = 12;
  const std::string full = line(kBar, p.label);
  if (common::display_width(full) <= width) return full;
  // The step name is cut first (it is also in the plan and the log), down to a readable start.
  const std::size_t without_label = common::display_width(line(kBar, ""));
  if (without_label + 2 + kShortestLabel <= width)
    return line(kBar, common::truncate_to_width(p.label, width - without_label - 2));
  // Then the bar shortens, then it goes; the counts and the ETA stay longest.
  const std::size_t bare = common::display_width(line(0, ""));
  if (bare + 3 + kShortestBar <= width) return line(std::min(kBar, width - bare - 3), "");
  return common::truncate_to_width(line(0, ""), width);
}

void ProgressDisplay::progress(const sequencer::Progress& p) {
  if (quiet_) return;
  if (tty_) {
    // One column spare: a line that fills the last column leaves some terminals waiting to
    // wrap, and the next redraw would start on a new line.
    fmt::print(out_, "\r\033[K{}", bar_line(p, width_ > 1 ? width_ - 1 : 1));
    std::fflush(out_);
    bar_shown_ = true;
  } else if (p.step_index != last_step_) {
    const int pct = static_cast<int>(std::floor(p.fraction * 100.0));
    fmt::print(out_, "{}",
               common::wrap_text(fmt::format("[{:3}%] step {}/{}: {} (ETA {})", pct,
                                             std::min(p.step_index + 1, p.step_count), p.step_count,
                                             p.label, common::format_duration(p.eta_s)),
                                 width_, "", "  "));
    last_step_ = p.step_index;
  }
}

void ProgressDisplay::note(const std::string& line) {
  if (bar_shown_) {
    fmt::print(out_, "\r\033[K");
    bar_shown_ = false;
  }
  fmt::print(out_, "{}", common::wrap_text(line, width_, "", "  "));
}

void ProgressDisplay::finish() {
  if (bar_shown_) fmt::print(out_, "\n");
  bar_shown_ = false;
}

}  // namespace hb::cli
