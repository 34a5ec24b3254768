#pragma once
// Progress for the technician: a one-line bar with step name, percentage and ETA on a
// terminal, redrawn in place and never wider than the terminal (the step name gives way
// first, then the bar); plain lines (one per step) otherwise, so logs and CI stay readable.
// It observes a run after the store (app::Recorder) and prints its events as notes, wrapped
// to the width.
#include <cstdio>
#include <string>

#include "hb/sequencer/run.hpp"

namespace hb::cli {

class ProgressDisplay final : public sequencer::RunObserver {
 public:
  // `out` is normally stderr; results go to stdout. `width`: the terminal's columns, no line
  // wider (std::string::npos: no limit, for a log).
  ProgressDisplay(std::FILE* out, bool quiet, std::size_t width);
  ~ProgressDisplay() override { finish(); }

  void step_started(const sequencer::PlannedStep&, const std::optional<sequencer::Vec3>&) override {
  }
  void samples(const sequencer::PlannedStep&, const std::vector<instruments::MagSample>&) override {
  }
  void step_completed(const sequencer::PlannedStep&,
                      const std::optional<sequencer::Vec3>&) override {}
  void step_failed(const sequencer::PlannedStep&, const std::string&) override {}
  void event(common::EventKind kind, const std::string& message) override;
  void progress(const sequencer::Progress& p) override;

  void note(const std::string& line);  // a line that must not be overwritten by the bar
  void finish();

  // The bar's line for `p` in at most `width` columns.
  static std::string bar_line(const sequencer::Progress& p, std::size_t width);

 private:
  std::FILE* out_;
  bool tty_;
  bool quiet_;
  std::size_t width_;
  bool bar_shown_ = false;
  std::size_t last_step_ = static_cast<std::size_t>(-1);
};

}  // namespace hb::cli
