#pragma once
// The observer of a run that stores it (every step and sample, at least at every step
// boundary), then passes each call on to a live observer (a progress display, the station's
// event stream). The store comes first: what a person sees has been recorded.
//
// On a clock whose waits take real time (a real bench, a paced simulation) every call is
// committed as it comes, and a long dwell every 2 s of lab time, so a crash or a kill -9 loses
// seconds of lab time. On the plain virtual clock, whose whole run takes a fraction of a second
// and which nobody watches as it happens, the calls share one store batch up to the next
// prompt (a person may take minutes to answer) or the end of the run (finish()).
#include <functional>
#include <string>
#include <vector>

#include "hb/db/store.hpp"
#include "hb/sequencer/run.hpp"

namespace hb::app {

class Recorder final : public sequencer::RunObserver {
 public:
  // `live` may be null; it must outlive the recorder.
  Recorder(db::Store& store, int64_t run_id, instruments::Clock& clock,
           sequencer::RunObserver* live = nullptr);
  void step_started(const sequencer::PlannedStep& step,
                    const std::optional<sequencer::Vec3>& readback_nT) override;
  void samples(const sequencer::PlannedStep& step,
               const std::vector<instruments::MagSample>& batch) override;
  void step_completed(const sequencer::PlannedStep& step,
                      const std::optional<sequencer::Vec3>& readback_nT) override;
  void step_failed(const sequencer::PlannedStep& step, const std::string& reason) override;
  void event(common::EventKind kind, const std::string& message) override;
  void environment(double celsius, const std::string& message) override;
  // A plateau's dwell: its temperature into the store (table step_temperatures).
  void dwell_temperature(const sequencer::PlannedStep& step, double air_C, double dut_C) override;
  void soak_progress(const sequencer::PlannedStep& step, const sequencer::SoakProgress& p) override;
  void progress(const sequencer::Progress& p) override;

  // Commits what a batched run recorded; call it once the run has ended. The destructor does
  // too, when it was not called.
  void finish();
  // A write found the disk full: the run stopped for that, not for the bench.
  bool disk_full() const { return disk_full_; }
  ~Recorder() override;
  Recorder(const Recorder&) = delete;
  Recorder& operator=(const Recorder&) = delete;

 private:
  std::string now() const;
  void flush(int idx);
  void tell_live(const std::function<void(sequencer::RunObserver&)>& call);
  // Runs a write of the store, noting a full disk before the error goes on to the sequencer.
  template <class Write>
  void write(Write&& w) {
    try {
      w();
    } catch (const db::DbError& e) {
      if (e.disk_full()) disk_full_ = true;
      throw;
    }
  }

  db::Store& store_;
  int64_t run_id_;
  instruments::Clock& clock_;
  sequencer::RunObserver* live_;
  std::vector<db::SampleRecord> pending_;
  int64_t seq_ = 0;
  bool step_open_ = false;
  double last_flush_s_ = 0.0;
  const bool batched_;  // the clock's waits take no real time
  bool disk_full_ = false;
};

// The planned steps as store rows.
std::vector<db::StepRecord> to_step_records(const sequencer::Plan& plan);

}  // namespace hb::app
