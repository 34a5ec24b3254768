#include "hb/app/recorder.hpp"

namespace hb::app {

namespace {
// A long dwell (a 2-minute zero-field session) is committed in pieces too, so a crash loses
// seconds of lab time, not the session's data; the step still counts only when complete.
// Lab time on a real and a paced clock alike: a paced simulated run stores what a real one
// would, so a kill of it meets the same partly stored steps a crash of a real run leaves.
constexpr double kFlushInterval_s = 2.0;
}  // namespace

Recorder::Recorder(db::Store& store, int64_t run_id, instruments::Clock& clock,
                   sequencer::RunObserver* live)
    : store_(store),
      run_id_(run_id),
      clock_(clock),
      live_(live),
      batched_(!clock.waits_in_real_time()) {}

Recorder::~Recorder() {
  try {
    finish();
  } catch (const std::exception&) {
    // A destructor must not throw; a caller that wants to know calls finish() itself.
  }
}

void Recorder::finish() {
  if (batched_) write([&] { store_.end_batch(); });
}

std::string Recorder::now() const { return clock_.wall_time_iso(clock_.now_s()); }

void Recorder::step_started(const sequencer::PlannedStep& step,
                            const std::optional<sequencer::Vec3>& readback_nT) {
  if (batched_) {
    // What came before is committed before a prompt waits for a person.
    if (step.kind == sequencer::StepKind::prompt) {
      write([&] { store_.end_batch(); });
    } else if (!store_.in_batch()) {
      write([&] { store_.begin_batch(); });
    }
  }
  pending_.clear();
  seq_ = 0;
  write([&] { store_.start_step(run_id_, static_cast<int>(step.index), readback_nT, now()); });
  step_open_ = true;
  last_flush_s_ = clock_.now_s();
  tell_live([&](sequencer::RunObserver& o) { o.step_started(step, readback_nT); });
}

void Recorder::samples(const sequencer::PlannedStep& step,
                       const std::vector<instruments::MagSample>& batch) {
  for (const auto& m : batch) {
    db::SampleRecord r;
    r.seq = seq_++;
    r.t_s = m.t_s;
    r.field_nT = m.field_nT;
    r.raw = m.raw;
    r.valid = m.valid;
    pending_.push_back(r);
  }
  if (!batched_ && clock_.now_s() - last_flush_s_ >= kFlushInterval_s)
    flush(static_cast<int>(step.index));
  tell_live([&](sequencer::RunObserver& o) { o.samples(step, batch); });
}

void Recorder::flush(int idx) {
  if (pending_.empty()) return;
  write([&] { store_.append_samples(run_id_, idx, pending_); });
  pending_.clear();
  last_flush_s_ = clock_.now_s();
}

void Recorder::step_completed(const sequencer::PlannedStep& step,
                              const std::optional<sequencer::Vec3>& readback_nT) {
  write([&] {
    store_.complete_step(run_id_, static_cast<int>(step.index), pending_, readback_nT, now());
  });
  pending_.clear();
  step_open_ = false;
  tell_live([&](sequencer::RunObserver& o) { o.step_completed(step, readback_nT); });
}

void Recorder::step_failed(const sequencer::PlannedStep& step, const std::string& reason) {
  const int idx = static_cast<int>(step.index);
  // A step that failed before it started (during settling) has nothing to keep.
  if (!step_open_) write([&] { store_.start_step(run_id_, idx, std::nullopt, now()); });
  flush(idx);
  write([&] { store_.fail_step(run_id_, idx, reason, now()); });
  step_open_ = false;
  tell_live([&](sequencer::RunObserver& o) { o.step_failed(step, reason); });
}

void Recorder::event(common::EventKind kind, const std::string& message) {
  write([&] { store_.add_event(run_id_, kind, message, now()); });
  tell_live([&](sequencer::RunObserver& o) { o.event(kind, message); });
}

void Recorder::dwell_temperature(const sequencer::PlannedStep& step, double air_C, double dut_C) {
  db::StepTemperatureRecord t;
  t.idx = static_cast<int>(step.index);
  t.plateau = step.plateau;
  t.plateau_C = step.plateau_C.value_or(0.0);
  t.air_C = air_C;
  t.dut_C = dut_C;
  write([&] { store_.record_step_temperature(run_id_, t); });
  tell_live([&](sequencer::RunObserver& o) { o.dwell_temperature(step, air_C, dut_C); });
}

void Recorder::soak_progress(const sequencer::PlannedStep& step, const sequencer::SoakProgress& p) {
  tell_live([&](sequencer::RunObserver& o) { o.soak_progress(step, p); });
}

void Recorder::environment(double celsius, const std::string& message) {
  write(
      [&] { store_.add_event(run_id_, common::EventKind::environment, message, now(), celsius); });
  tell_live([&](sequencer::RunObserver& o) { o.environment(celsius, message); });
}

void Recorder::progress(const sequencer::Progress& p) {
  tell_live([&](sequencer::RunObserver& o) { o.progress(p); });
}

// What a person watches must never stop what the bench records: a live view that fails (a
// closed terminal pipe, a broken viewer) is dropped, and the run log says so.
void Recorder::tell_live(const std::function<void(sequencer::RunObserver&)>& call) {
  if (live_ == nullptr) return;
  try {
    call(*live_);
  } catch (const std::exception& e) {
    live_ = nullptr;
    store_.add_event(run_id_, common::EventKind::live_view,
                     std::string("the live view failed and was dropped: ") + e.what(), now());
  }
}

std::vector<db::StepRecord> to_step_records(const sequencer::Plan& plan) {
  std::vector<db::StepRecord> out;
  out.reserve(plan.steps.size());
  for (const auto& s : plan.steps) {
    db::StepRecord r;
    r.idx = static_cast<int>(s.index);
    r.kind = sequencer::to_string(s.kind);
    r.role = sequencer::to_string(s.role);
    r.label = s.label;
    r.source = s.source;
    r.field_nT = s.field_nT;
    r.settle_s = s.settle_s;
    r.samples_planned = static_cast<int64_t>(s.samples);
    r.tolerance_nT = s.field_tolerance_nT;
    if (s.session >= 0) r.session = s.session;
    r.power_session = s.power_session;
    if (s.role == sequencer::StepRole::validation) r.limit_per_axis_nT = s.limit_per_axis_nT;
    out.push_back(r);
  }
  return out;
}

}  // namespace hb::app
