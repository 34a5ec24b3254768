#pragma once
// The observer of a run that stores it (every step and sample, at least at every step
// boundary) and shows progress.
#include <chrono>
#include <string>
#include <vector>

#include "display.hpp"
#include "hb/db/store.hpp"
#include "hb/sequencer/run.hpp"

namespace hb::bench {

class Recorder final : public sequencer::RunObserver {
 public:
  // `pace_lab_s_per_s` > 0 paces a virtual-clock run: every callback waits until the real
  // time elapsed is at least the lab time elapsed divided by it (`--sim-speed`), so a
  // simulated run lasts long enough to be interrupted at a chosen moment (the kill tests).
  Recorder(db::Store& store, int64_t run_id, instruments::Clock& clock, ProgressDisplay& display,
           double pace_lab_s_per_s = 0.0);
  void step_started(const sequencer::PlannedStep& step,
                    const std::optional<sequencer::Vec3>& readback_nT) override;
  void samples(const sequencer::PlannedStep& step,
               const std::vector<instruments::MagSample>& batch) override;
  void step_completed(const sequencer::PlannedStep& step,
                      const std::optional<sequencer::Vec3>& readback_nT) override;
  void step_failed(const sequencer::PlannedStep& step, const std::string& reason) override;
  void event(const std::string& kind, const std::string& message) override;
  void progress(const sequencer::Progress& p) override;

 private:
  std::string now() const;
  void flush(int idx);
  void pace() const;

  db::Store& store_;
  int64_t run_id_;
  instruments::Clock& clock_;
  ProgressDisplay& display_;
  std::vector<db::SampleRecord> pending_;
  int64_t seq_ = 0;
  bool step_open_ = false;
  double last_flush_s_ = 0.0;
  double pace_ = 0.0;
  double lab_start_s_ = 0.0;
  std::chrono::steady_clock::time_point real_start_;
};

// The planned steps as store rows.
std::vector<db::StepRecord> to_step_records(const sequencer::Plan& plan);

}  // namespace hb::bench
