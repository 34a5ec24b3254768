// The recorder: every step and sample reaches the store before anyone is told, long dwells
// are committed in pieces (a run on the virtual clock in one batch up to a prompt or its end),
// and a live view that fails is dropped, never the run.
#include <stdexcept>

#include "hb/app/recorder.hpp"
#include "hb/sequencer/recipe.hpp"
#include "run_fixture.hpp"

namespace hb::test {
namespace {

using sequencer::PlannedStep;

// Records what it is told, and what the store held at that moment.
class Spy final : public sequencer::RunObserver {
 public:
  Spy(db::Store& store, int64_t run) : store_(store), run_(run) {}
  void step_started(const PlannedStep& s, const std::optional<sequencer::Vec3>&) override {
    calls.push_back("started " + std::to_string(s.index));
  }
  void samples(const PlannedStep&, const std::vector<instruments::MagSample>& batch) override {
    calls.push_back("samples " + std::to_string(batch.size()));
  }
  void step_completed(const PlannedStep& s, const std::optional<sequencer::Vec3>&) override {
    calls.push_back("completed " + std::to_string(s.index) + " stored " +
                    std::to_string(store_.count_samples(run_, false)));
  }
  void step_failed(const PlannedStep& s, const std::string& why) override {
    calls.push_back("failed " + std::to_string(s.index) + " " + why);
  }
  void event(common::EventKind event_kind, const std::string&) override {
    const std::string kind = common::to_string(event_kind);
    if (throw_on_event) throw std::runtime_error("viewer gone");
    calls.push_back("event " + kind);
  }
  void progress(const sequencer::Progress&) override { calls.push_back("progress"); }

  std::vector<std::string> calls;
  bool throw_on_event = false;

 private:
  db::Store& store_;
  int64_t run_;
};

class RecorderTest : public RunFixtureTest {
 protected:
  void SetUp() override {
    store_.emplace(open_store(db_path()));
    plan_ = sequencer::load_recipe_file(recipe("quick.json"));
    db::RunRecord r;
    r.uuid = "recorder-test";
    r.recipe_name = plan_.recipe_name;
    r.recipe_text = "{}";
    r.recipe_sha256 = "x";
    r.config_json = "{}";
    r.dut_serial = "REC-1";
    r.started_at = "2026-01-01T00:00:00.000Z";
    started_.emplace(store_->start_run(r, to_step_records(plan_)));
  }

  std::vector<instruments::MagSample> readings(std::size_t n, double t0_s, double dt_s) {
    std::vector<instruments::MagSample> out(n);
    for (std::size_t k = 0; k < n; ++k) out[k].t_s = t0_s + dt_s * static_cast<double>(k);
    return out;
  }

  const PlannedStep& dwell() const { return plan_.steps[1]; }  // zero field, session 1/2

  std::optional<db::Store> store_;
  sequencer::Plan plan_;
  std::optional<db::Store::StartedRun> started_;
  std::unique_ptr<instruments::Clock> clock_ = instruments::make_virtual_clock();
};

TEST_F(RecorderTest, EveryCallReachesTheStoreBeforeTheLiveView) {
  Spy spy(*store_, started_->id);
  Recorder rec(*store_, started_->id, *clock_, &spy);
  rec.step_started(dwell(), sequencer::Vec3{0, 0, 0});
  rec.samples(dwell(), readings(10, 0.0, 0.1));
  rec.step_completed(dwell(), sequencer::Vec3{0, 0, 0});
  rec.event(common::EventKind::warning, "hello");
  rec.progress({});
  EXPECT_EQ(spy.calls, (std::vector<std::string>{"started 1", "samples 10", "completed 1 stored 10",
                                                 "event warning", "progress"}));
  const auto steps = store_->steps(started_->id);
  EXPECT_STREQ(common::to_string(steps[1].status), "completed");
  EXPECT_EQ(steps[1].n_valid, 10);
  EXPECT_STREQ(common::to_string(store_->events(started_->id).back().kind), "warning");
}

TEST_F(RecorderTest, ALongDwellIsCommittedEveryTwoSecondsOfLabTime) {
  // A clock whose waits take real time (a paced one here, 1000× real time), as a real bench's.
  const auto paced = instruments::make_paced_clock(1000.0);
  Recorder rec(*store_, started_->id, *paced);
  db::Store other = open_store(db_path());  // what another process sees
  rec.step_started(dwell(), std::nullopt);
  rec.samples(dwell(), readings(10, 0.0, 0.1));
  EXPECT_EQ(other.count_samples(started_->id, false), 0) << "held until 2 s have passed";
  paced->sleep_until(2.5);
  rec.samples(dwell(), readings(5, 1.0, 0.1));
  EXPECT_EQ(other.count_samples(started_->id, false), 15);
  EXPECT_STREQ(common::to_string(other.steps(started_->id)[1].status), "running")
      << "a step counts only when done";
}

TEST_F(RecorderTest, OnTheVirtualClockARunIsCommittedBeforeAPromptAndAtItsEnd) {
  Recorder rec(*store_, started_->id, *clock_);
  db::Store other = open_store(db_path());
  rec.step_started(dwell(), std::nullopt);
  rec.samples(dwell(), readings(10, 0.0, 0.1));
  clock_->sleep_until(2.5);
  rec.samples(dwell(), readings(5, 1.0, 0.1));
  rec.step_completed(dwell(), std::nullopt);
  EXPECT_EQ(store_->count_samples(started_->id, false), 15) << "the run's own view";
  EXPECT_EQ(other.count_samples(started_->id, false), 0) << "one batch, not yet committed";
  PlannedStep prompt = plan_.steps[3];
  prompt.kind = sequencer::StepKind::prompt;
  rec.step_started(prompt, std::nullopt);
  EXPECT_EQ(other.count_samples(started_->id, false), 15) << "committed before a person is asked";
  EXPECT_STREQ(common::to_string(other.steps(started_->id)[1].status), "completed");
  rec.step_completed(prompt, std::nullopt);
  rec.step_started(plan_.steps[4], std::nullopt);
  rec.samples(plan_.steps[4], readings(4, 3.0, 0.1));
  rec.step_completed(plan_.steps[4], std::nullopt);
  rec.event(common::EventKind::warning, "the end");
  EXPECT_EQ(other.count_samples(started_->id, false), 15);
  rec.finish();
  EXPECT_EQ(other.count_samples(started_->id, false), 19);
  EXPECT_EQ(other.events(started_->id).back().kind, common::EventKind::warning);
}

TEST_F(RecorderTest, AFailedStepKeepsWhatItRecorded) {
  Recorder rec(*store_, started_->id, *clock_);
  rec.step_started(dwell(), std::nullopt);
  rec.samples(dwell(), readings(7, 0.0, 0.1));
  rec.step_failed(dwell(), "sensor silent");
  EXPECT_EQ(store_->count_samples(started_->id, false), 7);
  EXPECT_STREQ(common::to_string(store_->steps(started_->id)[1].status), "failed");
  // A step that failed before it started (while settling) is stored as failed too.
  rec.step_failed(plan_.steps[3], "readback out of tolerance");
  EXPECT_STREQ(common::to_string(store_->steps(started_->id)[3].status), "failed");
}

TEST_F(RecorderTest, ALiveViewThatFailsIsDroppedAndLogged) {
  Spy spy(*store_, started_->id);
  spy.throw_on_event = true;
  Recorder rec(*store_, started_->id, *clock_, &spy);
  rec.event(common::EventKind::retry, "one");
  rec.progress({});  // not told any more
  rec.step_started(dwell(), std::nullopt);
  rec.samples(dwell(), readings(3, 0.0, 0.1));
  rec.step_completed(dwell(), std::nullopt);
  EXPECT_TRUE(spy.calls.empty());
  const auto events = store_->events(started_->id);
  ASSERT_EQ(events.size(), 2u);
  EXPECT_STREQ(common::to_string(events[0].kind), "retry");
  EXPECT_STREQ(common::to_string(events[1].kind), "live-view");
  EXPECT_NE(events[1].message.find("viewer gone"), std::string::npos);
  EXPECT_STREQ(common::to_string(store_->steps(started_->id)[1].status), "completed");
}

}  // namespace
}  // namespace hb::test
