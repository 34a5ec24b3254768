// The run state machine on the in-process simulated bench (virtual clock): every way a run can
// end leaves the coil at zero field with its output off, and says why.
#include <gtest/gtest.h>

#include <algorithm>
#include <array>
#include <atomic>
#include <cmath>
#include <cstdint>
#include <functional>
#include <map>
#include <memory>
#include <stdexcept>
#include <string>
#include <vector>

#include "hb/instruments/clock.hpp"
#include "hb/sequencer/recipe.hpp"
#include "hb/sequencer/run.hpp"
#include "hb/sim/sim_instruments.hpp"

namespace hb::sequencer {
namespace {

using instruments::InstrumentError;
using instruments::MagSample;

// quick.json: 2 power-cycled zero-field sessions, 6 sweep dwells, 2 validation dwells.
Plan quick_plan() { return load_recipe_file(std::string(HB_SOURCE_DIR) + "/recipes/quick.json"); }

std::size_t first_step_of(const Plan& plan, StepRole role) {
  for (const auto& s : plan.steps)
    if (s.role == role) return s.index;
  throw std::logic_error("no such step");
}

struct SimBench {
  explicit SimBench(const sim::SimConfig& config = {}) : world(config, *clock) {}
  std::unique_ptr<instruments::Clock> clock = instruments::make_virtual_clock();
  sim::SimWorld world;
  sim::SimCoilController coil{world};
  sim::SimMagnetometer mag{world};
  sim::SimPowerSwitch power{world};
  Instruments instruments(instruments::Magnetometer* m = nullptr) {
    return {coil, m ? *m : static_cast<instruments::Magnetometer&>(mag), &power, *clock};
  }
};

// Records everything; hooks let a test act at a chosen moment of the run.
class TestObserver : public RunObserver {
 public:
  std::function<void(const PlannedStep&, std::size_t batch)> on_samples;
  std::function<void(const PlannedStep&)> on_completed;
  std::vector<std::size_t> started, completed, failed;
  std::map<std::size_t, std::size_t> samples_of;  // step -> readings received
  std::vector<std::pair<std::string, std::string>> events;
  std::vector<Progress> progress_seen;
  double last_sample_t_s = 0.0;
  // The longest run of consecutive valid readings with identical counts, within a dwell.
  std::size_t longest_identical = 0;

  void step_started(const PlannedStep& s, const std::optional<Vec3>&) override {
    started.push_back(s.index);
    batches_ = 0;
  }
  void samples(const PlannedStep& s, const std::vector<MagSample>& batch) override {
    samples_of[s.index] += batch.size();
    for (const auto& m : batch) {
      last_sample_t_s = m.t_s;
      if (!m.valid) continue;
      identical_ = s.index == streak_step_ && m.raw == last_raw_ ? identical_ + 1 : 1;
      streak_step_ = s.index;
      last_raw_ = m.raw;
      longest_identical = std::max(longest_identical, identical_);
    }
    if (on_samples) on_samples(s, batches_++);
  }
  void step_completed(const PlannedStep& s, const std::optional<Vec3>&) override {
    if (on_completed) on_completed(s);
    completed.push_back(s.index);
  }
  void step_failed(const PlannedStep& s, const std::string&) override { failed.push_back(s.index); }
  void event(common::EventKind event_kind, const std::string& message) override {
    const std::string kind = common::to_string(event_kind);
    events.emplace_back(kind, message);
  }
  void progress(const Progress& p) override { progress_seen.push_back(p); }
  std::string message_of(const std::string& kind) const {
    for (const auto& e : events)
      if (e.first == kind) return e.second;
    return "";
  }

  std::size_t count(const std::string& kind) const {
    std::size_t n = 0;
    for (const auto& e : events) n += e.first == kind;
    return n;
  }

 private:
  std::size_t batches_ = 0;
  std::size_t identical_ = 0;
  std::size_t streak_step_ = 0;
  std::array<std::int32_t, 3> last_raw_{};
};

// The safe state, as the simulated controller itself reports it.
void expect_safe(SimBench& b, const TestObserver& obs) {
  EXPECT_FALSE(b.world.coil.status() & sim::CoilSystem::kStatusOutputOn) << "output still on";
  for (double c : b.world.coil.setpoint_nT()) EXPECT_EQ(c, 0.0) << "setpoint not zero";
  EXPECT_EQ(b.world.coil.watchdog_ms(), 0) << "watchdog still armed";
  // With the output off the field decays to the residual noise (0.5 nT rms).
  b.clock->sleep_for(5.0);
  for (double c : b.world.coil.readback_nT()) EXPECT_LT(std::abs(c), 5.0) << "field not zero";
  ASSERT_FALSE(obs.events.empty());
  EXPECT_EQ(obs.events.back().first, "safe-state");
  EXPECT_NE(obs.events.back().second.find("output off"), std::string::npos)
      << obs.events.back().second;
}

bool contains(const std::string& s, const std::string& part) {
  return s.find(part) != std::string::npos;
}

// Wraps the simulated sensor to fail or corrupt readings on cue.
class FaultyMagnetometer : public instruments::Magnetometer {
 public:
  explicit FaultyMagnetometer(instruments::Magnetometer& inner) : inner_(inner) {}
  std::function<void(std::size_t call)> before_read;  // may throw
  std::function<void(std::vector<MagSample>&)> after_read;

  instruments::Identity identify() override { return inner_.identify(); }
  void configure(const instruments::MagnetometerSettings& s) override {
    ++configures;
    inner_.configure(s);
  }
  void start_stream() override { inner_.start_stream(); }
  void stop_stream() override { inner_.stop_stream(); }
  std::vector<MagSample> read(std::size_t n, double timeout_s) override {
    const std::size_t call = reads++;
    if (before_read) before_read(call);
    auto out = inner_.read(n, timeout_s);
    if (after_read) after_read(out);
    return out;
  }
  void power_cycled() override { inner_.power_cycled(); }
  instruments::MagnetometerCounters counters() const override { return inner_.counters(); }
  std::size_t reads = 0;
  std::size_t configures = 0;

 private:
  instruments::Magnetometer& inner_;
};

// Wraps the simulated controller so a call can fail on cue.
class FlakyCoil : public instruments::CoilController {
 public:
  explicit FlakyCoil(instruments::CoilController& inner) : inner_(inner) {}
  std::function<void(const std::string& call)> before;  // may throw

  instruments::Identity identify() override { return inner_.identify(); }
  double field_limit_nT() override { return inner_.field_limit_nT(); }
  void set_field(const Vec3& setpoint_nT) override {
    hook("set_field");
    inner_.set_field(setpoint_nT);
  }
  Vec3 read_field() override { return inner_.read_field(); }
  Vec3 read_current_A() override { return inner_.read_current_A(); }
  void set_output(bool enabled) override {
    hook(enabled ? "set_output(on)" : "set_output(off)");
    inner_.set_output(enabled);
  }
  instruments::CoilStatus status() override { return inner_.status(); }
  void reset_faults() override { inner_.reset_faults(); }
  void arm_watchdog(std::chrono::milliseconds timeout) override { inner_.arm_watchdog(timeout); }
  void disarm_watchdog() override {
    hook("disarm_watchdog");
    inner_.disarm_watchdog();
  }

 private:
  void hook(const std::string& call) {
    if (before) before(call);
  }
  instruments::CoilController& inner_;
};

class RunPlan : public ::testing::Test {
 protected:
  RunOptions options() {
    RunOptions o;
    o.assume_yes = true;
    o.stop_requested = &stop_;
    return o;
  }
  Plan plan_ = quick_plan();
  SimBench b_;
  TestObserver obs_;
  std::atomic<bool> stop_{false};
};

TEST_F(RunPlan, CompletesEveryStepAndLeavesTheBenchSafe) {
  const auto r = run_plan(plan_, b_.instruments(), obs_, options());
  EXPECT_EQ(r.outcome, RunOutcome::completed) << r.reason;
  EXPECT_EQ(r.steps_completed, plan_.steps.size());
  EXPECT_EQ(obs_.completed.size(), plan_.steps.size());
  EXPECT_TRUE(obs_.failed.empty());
  EXPECT_EQ(r.retries, 0u);
  expect_safe(b_, obs_);
}

TEST_F(RunPlan, EveryPowerCycleIsInTheRunLog) {
  // A DUT relay left open: the power-up before the first step is logged, then each of
  // quick.json's two power cycles with its times and the power session it starts.
  b_.world.coil.set_dut_power(false);
  const auto r = run_plan(plan_, b_.instruments(), obs_, options());
  EXPECT_EQ(r.outcome, RunOutcome::completed) << r.reason;
  std::vector<std::string> cycles;
  for (const auto& [kind, message] : obs_.events)
    if (kind == "power-cycle") cycles.push_back(message);
  ASSERT_EQ(cycles.size(), 3u);
  EXPECT_TRUE(contains(cycles[0], "switched on before the first step")) << cycles[0];
  std::size_t n = 1;
  for (const auto& s : plan_.steps) {
    if (s.kind != StepKind::power_cycle) continue;
    ASSERT_LT(n, cycles.size());
    EXPECT_EQ(cycles[n], "step " + std::to_string(s.index) +
                             ": DUT power off for 0.5 s, on for 1 s, the sensor configured again "
                             "(power session " +
                             std::to_string(s.power_session) + ")");
    ++n;
  }
}

TEST_F(RunPlan, AStopMidDwellAbortsSafelyAndKeepsTheReadingsSoFar) {
  const std::size_t k = first_step_of(plan_, StepRole::fit);
  obs_.on_samples = [&](const PlannedStep& s, std::size_t batch) {
    if (s.index == k && batch == 0) stop_ = true;
  };
  const auto r = run_plan(plan_, b_.instruments(), obs_, options());
  EXPECT_EQ(r.outcome, RunOutcome::aborted);
  EXPECT_TRUE(contains(r.reason, "operator")) << r.reason;
  EXPECT_EQ(obs_.failed, std::vector<std::size_t>{k});
  EXPECT_GT(obs_.samples_of[k], 0u);
  EXPECT_LT(obs_.samples_of[k], plan_.steps[k].samples);
  EXPECT_EQ(r.steps_completed, k);
  EXPECT_EQ(obs_.count("aborted"), 1u);
  expect_safe(b_, obs_);
}

TEST_F(RunPlan, AStopBeforeTheStartDrivesNothing) {
  stop_ = true;
  const auto r = run_plan(plan_, b_.instruments(), obs_, options());
  EXPECT_EQ(r.outcome, RunOutcome::aborted);
  EXPECT_TRUE(obs_.started.empty());
  EXPECT_TRUE(obs_.failed.empty());  // no step was in progress
  expect_safe(b_, obs_);
}

TEST_F(RunPlan, ASensorThatLosesPowerMidRunFailsWithNoReadingAfterOneRetry) {
  const std::size_t k = first_step_of(plan_, StepRole::fit) + 1;
  obs_.on_samples = [&](const PlannedStep& s, std::size_t batch) {
    if (s.index == k && batch == 0) b_.world.coil.set_dut_power(false);  // cable pulled
  };
  const auto r = run_plan(plan_, b_.instruments(), obs_, options());
  EXPECT_EQ(r.outcome, RunOutcome::failed);
  EXPECT_TRUE(contains(r.reason, "no reading")) << r.reason;
  EXPECT_TRUE(contains(r.reason, "after restarting the stream")) << r.reason;
  EXPECT_TRUE(contains(r.reason, "the DUT power relay is off")) << r.reason;
  EXPECT_EQ(r.retries, 1u);
  EXPECT_EQ(obs_.count("retry"), 1u);
  EXPECT_EQ(obs_.failed, std::vector<std::size_t>{k});
  EXPECT_EQ(r.steps_completed, k);
  expect_safe(b_, obs_);
}

TEST_F(RunPlan, ALatchedCoilFaultMidZeroFieldSessionFailsNamingTheFault) {
  // At zero field the readback cannot show the dropped output: the status must.
  const std::size_t k = first_step_of(plan_, StepRole::zero_field);
  obs_.on_samples = [&](const PlannedStep& s, std::size_t batch) {
    if (s.index == k && batch == 1)
      b_.world.coil.latch_fault(
          static_cast<std::uint16_t>(instruments::CoilFault::over_temperature));
  };
  const auto r = run_plan(plan_, b_.instruments(), obs_, options());
  EXPECT_EQ(r.outcome, RunOutcome::failed);
  EXPECT_TRUE(contains(r.reason, "over-temperature")) << r.reason;
  EXPECT_EQ(obs_.failed, std::vector<std::size_t>{k});
  // The status is read after every batch: the dwell ends at the next one, not at its end.
  EXPECT_EQ(obs_.samples_of[k], 2 * static_cast<std::size_t>(plan_.sensor.rate_hz));
  EXPECT_LT(obs_.samples_of[k], plan_.steps[k].samples);
  expect_safe(b_, obs_);
  EXPECT_TRUE(contains(obs_.events.back().second, "over-temperature"));
}

TEST_F(RunPlan, AnInterlockOpenedMidSweepFails) {
  const std::size_t k = first_step_of(plan_, StepRole::fit);
  obs_.on_samples = [&](const PlannedStep& s, std::size_t batch) {
    if (s.index == k && batch == 0) b_.world.coil.set_interlock_closed(false);
  };
  const auto r = run_plan(plan_, b_.instruments(), obs_, options());
  EXPECT_EQ(r.outcome, RunOutcome::failed);
  EXPECT_TRUE(contains(r.reason, "interlock open")) << r.reason;
  EXPECT_TRUE(contains(r.reason, "dropped its output")) << r.reason;
  expect_safe(b_, obs_);
}

TEST_F(RunPlan, AReadbackThatNeverComesWithinToleranceFails) {
  // A controller slewing at 20 nT/s needs 100 s for the first 2000 nT level: far beyond the
  // settle time plus the granted extra.
  b_.world.coil.set_slew_nT_per_s(20.0);
  auto o = options();
  o.max_extra_settle_s = 3.0;
  const auto r = run_plan(plan_, b_.instruments(), obs_, o);
  EXPECT_EQ(r.outcome, RunOutcome::failed);
  EXPECT_TRUE(contains(r.reason, "not within")) << r.reason;
  const std::size_t k = first_step_of(plan_, StepRole::fit);
  EXPECT_EQ(obs_.failed, std::vector<std::size_t>{k});
  EXPECT_EQ(obs_.samples_of.count(k), 0u);  // it never started measuring
  expect_safe(b_, obs_);
}

TEST_F(RunPlan, AStreakOfInvalidReadingsFails) {
  FaultyMagnetometer faulty(b_.mag);
  const std::size_t k = first_step_of(plan_, StepRole::validation);
  bool corrupt = false;
  obs_.on_completed = [&](const PlannedStep& s) { corrupt = corrupt || s.index + 1 == k; };
  faulty.after_read = [&](std::vector<MagSample>& batch) {
    if (corrupt)
      for (auto& m : batch) m.valid = false;
  };
  auto o = options();
  const auto r = run_plan(plan_, b_.instruments(&faulty), obs_, o);
  EXPECT_EQ(r.outcome, RunOutcome::failed);
  EXPECT_TRUE(contains(r.reason, "invalid readings in a row")) << r.reason;
  EXPECT_EQ(obs_.failed, std::vector<std::size_t>{k});
  EXPECT_EQ(obs_.samples_of[k], o.max_invalid_streak + 1);  // the streak itself is kept
  expect_safe(b_, obs_);
}

TEST_F(RunPlan, OneTransientReadFailureIsRetriedAndTheRunCompletes) {
  FaultyMagnetometer faulty(b_.mag);
  faulty.before_read = [&](std::size_t call) {
    if (call == 5) throw InstrumentError("magnetometer", "read", "late reply", true);
  };
  const auto r = run_plan(plan_, b_.instruments(&faulty), obs_, options());
  EXPECT_EQ(r.outcome, RunOutcome::completed) << r.reason;
  EXPECT_EQ(r.retries, 1u);
  ASSERT_EQ(obs_.count("retry"), 1u);
  for (const auto& [kind, message] : obs_.events)
    if (kind == "retry") {
      EXPECT_TRUE(contains(message, "late reply")) << message;
    }
  for (const auto& s : plan_.steps)
    if (s.kind == StepKind::dwell) {
      EXPECT_GE(obs_.samples_of[s.index], s.samples);
    }
  expect_safe(b_, obs_);
}

TEST_F(RunPlan, RetriesAreBoundedPerStepAndPerRun) {
  FaultyMagnetometer faulty(b_.mag);
  // Every fourth read fails: each dwell gets its one retry, until the run's budget is spent.
  faulty.before_read = [&](std::size_t call) {
    if (call % 4 == 3) throw InstrumentError("magnetometer", "read", "one bad frame", true);
  };
  auto o = options();
  o.max_read_retries = 2;
  const auto r = run_plan(plan_, b_.instruments(&faulty), obs_, o);
  EXPECT_EQ(r.outcome, RunOutcome::failed);
  EXPECT_TRUE(contains(r.reason, "one bad frame")) << r.reason;
  EXPECT_EQ(r.retries, 2u);
  EXPECT_EQ(obs_.count("retry"), 2u);
  expect_safe(b_, obs_);
}

TEST_F(RunPlan, AnErrorOfAnotherKindFromAnInstrumentStillEndsSafe) {
  FaultyMagnetometer faulty(b_.mag);
  faulty.before_read = [&](std::size_t call) {
    if (call == 3) throw std::out_of_range("driver bug");
  };
  const auto r = run_plan(plan_, b_.instruments(&faulty), obs_, options());
  EXPECT_EQ(r.outcome, RunOutcome::failed);
  EXPECT_TRUE(contains(r.reason, "unexpected error: driver bug")) << r.reason;
  EXPECT_EQ(obs_.failed.size(), 1u);
  expect_safe(b_, obs_);
}

TEST_F(RunPlan, AnObserverThatCannotStoreStillGetsTheBenchSafe) {
  // The store failing (disk full) mid-run: the run fails, the hardware is safe regardless.
  const std::size_t k = first_step_of(plan_, StepRole::fit);
  obs_.on_completed = [&](const PlannedStep& s) {
    if (s.index == k) throw std::runtime_error("db: complete_step: database or disk is full");
  };
  const auto r = run_plan(plan_, b_.instruments(), obs_, options());
  EXPECT_EQ(r.outcome, RunOutcome::failed);
  EXPECT_TRUE(contains(r.reason, "disk is full")) << r.reason;
  expect_safe(b_, obs_);
}

TEST_F(RunPlan, AResumeRunsOnlyTheStepsFromTheFirstOneGiven) {
  const std::size_t from = first_step_of(plan_, StepRole::fit);
  auto o = options();
  o.first_step = from;
  const auto r = run_plan(plan_, b_.instruments(), obs_, o);
  EXPECT_EQ(r.outcome, RunOutcome::completed) << r.reason;
  EXPECT_EQ(r.steps_completed, plan_.steps.size() - from);
  ASSERT_FALSE(obs_.started.empty());
  EXPECT_EQ(obs_.started.front(), from);
  ASSERT_FALSE(obs_.progress_seen.empty());
  EXPECT_GT(obs_.progress_seen.front().fraction, 0.0);  // the part already done counts
  expect_safe(b_, obs_);
}

TEST_F(RunPlan, ADeclinedPromptAborts) {
  Plan plan = plan_;
  PlannedStep prompt;
  prompt.index = 0;
  prompt.kind = StepKind::prompt;
  prompt.label = "operator";
  prompt.message = "Is the sensor mounted?";
  plan.steps.insert(plan.steps.begin(), prompt);
  for (std::size_t i = 0; i < plan.steps.size(); ++i) plan.steps[i].index = i;
  auto o = options();
  o.assume_yes = false;
  std::string asked;
  o.ask = [&](const std::string& m) {
    asked = m;
    return PromptAnswer{};
  };
  const auto r = run_plan(plan, b_.instruments(), obs_, o);
  EXPECT_EQ(r.outcome, RunOutcome::aborted);
  EXPECT_EQ(asked, "Is the sensor mounted?");
  EXPECT_EQ(obs_.failed, std::vector<std::size_t>{0});
  expect_safe(b_, obs_);
}

// A world whose schedule holds one fault at `at_s` of the virtual clock.
sim::SimConfig config_with(sim::FaultKind kind, double at_s) {
  sim::SimConfig c;
  sim::FaultSpec f;
  f.kind = kind;
  f.at_s = at_s;
  c.faults.push_back(f);
  return c;
}

// quick.json on the virtual clock: the two zero-field sessions end near 11 s, the sweep
// dwells follow (about 3.5 s each), so 15 s falls in the sweep.
constexpr double kMidSweep_s = 15.0;

TEST_F(RunPlan, AStuckSensorFailsAfterTheThresholdOfIdenticalReadings) {
  SimBench b(config_with(sim::FaultKind::sensor_stuck, kMidSweep_s));
  const auto o = options();
  const auto r = run_plan(plan_, b.instruments(), obs_, o);
  EXPECT_EQ(r.outcome, RunOutcome::failed);
  EXPECT_TRUE(contains(r.reason, "sensor stuck: raw counts (")) << r.reason;
  EXPECT_TRUE(contains(r.reason, "repeated by " + std::to_string(o.max_identical_readings) +
                                     " readings in a row after the field changed by"))
      << r.reason;
  ASSERT_EQ(obs_.failed.size(), 1u);
  EXPECT_EQ(plan_.steps[obs_.failed[0]].role, StepRole::fit);
  // The streak counts only after the next setpoint change (the next dwell, within 3.5 s, after
  // its 1.5 s settle): max_identical_readings readings at 10 Hz after it, within two dwells.
  const double streak_s = static_cast<double>(o.max_identical_readings - 1) / 10.0;
  EXPECT_GE(obs_.last_sample_t_s, kMidSweep_s + streak_s - 1e-9);
  EXPECT_LT(obs_.last_sample_t_s, kMidSweep_s + 10.0);
  EXPECT_EQ(obs_.count("failed"), 1u);
  expect_safe(b, obs_);
}

TEST_F(RunPlan, AControllerWhoseServerHeartbeatStopsFailsAsStopped) {
  SimBench b(config_with(sim::FaultKind::stop_server_heartbeat, kMidSweep_s));
  const auto r = run_plan(plan_, b.instruments(), obs_, options());
  EXPECT_EQ(r.outcome, RunOutcome::failed);
  EXPECT_TRUE(contains(r.reason, "coil controller stopped (server heartbeat frozen at"))
      << r.reason;
  ASSERT_EQ(obs_.failed.size(), 1u);
  EXPECT_EQ(plan_.steps[obs_.failed[0]].role, StepRole::fit);
  // Status reads about a second apart: two of them after the freeze tell, well within 2.5 s.
  EXPECT_LT(obs_.last_sample_t_s, kMidSweep_s + 2.5);
  expect_safe(b, obs_);
}

TEST_F(RunPlan, HonestPaperRunsNeverLookStuck) {
  const Plan paper = load_recipe_file(std::string(HB_SOURCE_DIR) + "/recipes/hmr2300-paper.json");
  for (const std::uint64_t seed : {1u, 2u, 3u}) {
    SCOPED_TRACE(seed);
    sim::SimConfig c;
    c.seed = seed;
    SimBench b(c);
    TestObserver obs;
    const auto o = options();
    const auto r = run_plan(paper, b.instruments(), obs, o);
    EXPECT_EQ(r.outcome, RunOutcome::completed) << r.reason;
    std::size_t readings = 0;
    for (const auto& [step, n] : obs.samples_of) readings += n;
    EXPECT_GE(readings, 16000u);
  }
}

// A sensor quieter than a count repeats its output for as long as the field stands still: a
// whole zero-field session of identical readings is no fault, as long as the readings follow
// every change of the field.
TEST_F(RunPlan, AQuietSensorInASteadyFieldIsNeverCalledStuck) {
  sim::SimConfig c;
  c.sensor.noise_nT = 0.0;
  c.sensor.session_sigma_nT = 0.0;
  c.coil.noise_nT = 0.0;
  SimBench b(c);
  TestObserver obs;
  const auto o = options();
  const auto r = run_plan(plan_, b.instruments(), obs, o);
  EXPECT_EQ(r.outcome, RunOutcome::completed) << r.reason;
  // Every dwell is one count repeated: far longer streaks than the threshold, all steady.
  EXPECT_GT(obs.longest_identical, 2 * o.max_identical_readings) << obs.longest_identical;
}

TEST_F(RunPlan, ProgressIsReportedForEveryBatchOfReadings) {
  const auto r = run_plan(plan_, b_.instruments(), obs_, options());
  ASSERT_EQ(r.outcome, RunOutcome::completed) << r.reason;
  const std::size_t k = first_step_of(plan_, StepRole::fit);  // 20 readings at 10 Hz: 2 batches
  std::vector<double> of_k;
  for (const auto& p : obs_.progress_seen)
    if (p.step_index == k) of_k.push_back(p.fraction);
  ASSERT_EQ(of_k.size(), 3u);  // the step's start, then each batch
  EXPECT_LT(of_k[0], of_k[1]);
  EXPECT_LT(of_k[1], of_k[2]);
  for (std::size_t i = 1; i < obs_.progress_seen.size(); ++i)
    EXPECT_LE(obs_.progress_seen[i - 1].fraction, obs_.progress_seen[i].fraction + 1e-12);
  EXPECT_EQ(obs_.progress_seen.back().fraction, 1.0);
}

TEST_F(RunPlan, TheRunLogTalliesTheSensorLink) {
  const auto r = run_plan(plan_, b_.instruments(), obs_, options());
  ASSERT_EQ(r.outcome, RunOutcome::completed) << r.reason;
  const auto frames = b_.mag.counters().frames;
  EXPECT_GT(frames, 0u);
  EXPECT_EQ(obs_.message_of("sensor-link"),
            std::to_string(frames) + " frames, 0 bad frames, 0 resyncs");
}

TEST_F(RunPlan, ASafeStateCommandThatFailsOnceIsRetried) {
  // A burst of refusals (two in a row) as the run stops: the bench still ends safe.
  FlakyCoil coil(b_.coil);
  int refusals = 0;
  coil.before = [&](const std::string& call) {
    if (stop_ && (call == "set_field" || call == "set_output(off)") && refusals < 2) {
      ++refusals;
      throw InstrumentError("coil controller", call, "Modbus exception 4", false);
    }
  };
  const std::size_t k = first_step_of(plan_, StepRole::fit);
  obs_.on_samples = [&](const PlannedStep& s, std::size_t) {
    if (s.index == k) stop_ = true;
  };
  const Instruments bench{coil, b_.mag, &b_.power, *b_.clock};
  const auto r = run_plan(plan_, bench, obs_, options());
  EXPECT_EQ(r.outcome, RunOutcome::aborted);
  EXPECT_EQ(refusals, 2);
  for (const auto& [kind, message] : obs_.events)
    EXPECT_FALSE(contains(message, "failed")) << message;
  expect_safe(b_, obs_);
}

TEST_F(RunPlan, AnOutputThatCannotBeSwitchedOffLeavesTheWatchdogArmed) {
  FlakyCoil coil(b_.coil);
  std::vector<std::string> calls;
  coil.before = [&](const std::string& call) {
    calls.push_back(call);
    if (call == "set_output(off)")
      throw InstrumentError("coil controller", call, "connection refused", true);
  };
  const std::size_t k = first_step_of(plan_, StepRole::fit);
  obs_.on_samples = [&](const PlannedStep& s, std::size_t) {
    if (s.index == k) stop_ = true;
  };
  const Instruments bench{coil, b_.mag, &b_.power, *b_.clock};
  const auto r = run_plan(plan_, bench, obs_, options());
  // An operator stop that could not be made safe is a failure, and says so.
  EXPECT_EQ(r.outcome, RunOutcome::failed);
  EXPECT_TRUE(contains(r.reason, "stopped by the operator")) << r.reason;
  EXPECT_TRUE(contains(r.reason, "could not be confirmed safe")) << r.reason;
  EXPECT_EQ(std::count(calls.begin(), calls.end(), "set_output(off)"), 3);
  EXPECT_EQ(std::count(calls.begin(), calls.end(), "disarm_watchdog"), 0);
  EXPECT_NE(b_.world.coil.watchdog_ms(), 0);
  EXPECT_TRUE(contains(obs_.message_of("safe-state"), "disable output failed 3 times"))
      << obs_.message_of("safe-state");
  std::size_t left_armed = 0;
  for (const auto& [kind, message] : obs_.events)
    left_armed += kind == "safe-state" && contains(message, "watchdog left armed");
  EXPECT_EQ(left_armed, 1u);
  EXPECT_EQ(obs_.events.back().first, "safe-state");
}

}  // namespace
}  // namespace hb::sequencer

namespace hb::sequencer {
namespace {

TEST_F(RunPlan, AWatchdogTripLeftByADeadHostIsClearedAtTakeoverAndLogged) {
  // What a killed host leaves on a real controller: the watchdog fault latched.
  b_.world.coil.latch_fault(static_cast<std::uint16_t>(instruments::CoilFault::watchdog));
  const auto r = run_plan(plan_, b_.instruments(), obs_, options());
  EXPECT_EQ(r.outcome, RunOutcome::completed) << r.reason;
  EXPECT_TRUE(contains(obs_.message_of("fault-reset"), "watchdog"))
      << obs_.message_of("fault-reset");
}

TEST_F(RunPlan, AnyOtherLatchedFaultAtTheStartRefusesTheRun) {
  b_.world.coil.latch_fault(static_cast<std::uint16_t>(instruments::CoilFault::watchdog) |
                            static_cast<std::uint16_t>(instruments::CoilFault::over_temperature));
  const auto r = run_plan(plan_, b_.instruments(), obs_, options());
  EXPECT_EQ(r.outcome, RunOutcome::failed);
  EXPECT_TRUE(contains(r.reason, "over-temperature")) << r.reason;
  EXPECT_EQ(r.steps_completed, 0u);
}

}  // namespace
}  // namespace hb::sequencer
