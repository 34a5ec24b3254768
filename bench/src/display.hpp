#pragma once
// Progress for the technician: a one-line bar with step name, percentage and ETA on a
// terminal; plain lines (one per step) otherwise, so logs and CI stay readable.
#include <cstdio>
#include <string>

#include "hb/sequencer/run.hpp"

namespace hb::bench {

class ProgressDisplay {
 public:
  // `out` is normally stderr; results go to stdout.
  ProgressDisplay(std::FILE* out, bool quiet);
  void update(const sequencer::Progress& p);
  void note(const std::string& line);  // a line that must not be overwritten by the bar
  void finish();

 private:
  std::FILE* out_;
  bool tty_;
  bool quiet_;
  bool bar_shown_ = false;
  std::size_t last_step_ = static_cast<std::size_t>(-1);
};

std::string format_duration(double s);

}  // namespace hb::bench
