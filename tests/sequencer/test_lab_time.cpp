// The estimate of lab time against what a run takes on the in-process simulated bench (whose
// virtual clock is the lab's time, so the comparison is exact and costs nothing), and the
// live ETA counting it down; prompts answered with who and when.
#include <gtest/gtest.h>

#include <atomic>
#include <cmath>
#include <memory>
#include <string>
#include <vector>

#include "hb/instruments/clock.hpp"
#include "hb/sequencer/recipe.hpp"
#include "hb/sequencer/run.hpp"
#include "hb/sim/sim_instruments.hpp"

namespace hb::sequencer {
namespace {

Plan recipe(const std::string& name) {
  return load_recipe_file(std::string(HB_SOURCE_DIR) + "/recipes/" + name);
}

// The in-process bench as the instrument factory describes it (instrument_timing of a "sim"
// configuration): the sensor takes no time to configure, and its invalid readings after a
// power-up land in the next dwell.
InstrumentTiming in_process() {
  InstrumentTiming t;
  t.sensor_configure_s = 0.0;
  t.sensor_stop_s = 0.0;
  t.invalid_after_power_up = sim::SensorModel::kInvalidAfterPulse;
  return t;
}

struct Bench {
  std::unique_ptr<instruments::Clock> clock = instruments::make_virtual_clock();
  sim::SimWorld world{sim::SimConfig{}, *clock};
  sim::SimCoilController coil{world};
  sim::SimMagnetometer mag{world};
  sim::SimPowerSwitch power{world};
  sequencer::Instruments bench() { return {coil, mag, &power, *clock}; }
};

// Notes the progress with the lab time it was reported at, and the events.
class Watch : public RunObserver {
 public:
  explicit Watch(instruments::Clock& clock) : clock_(clock) {}
  struct Seen {
    double at_s;
    Progress p;
  };
  std::vector<Seen> seen;
  std::vector<std::pair<std::string, std::string>> events;
  void step_started(const PlannedStep&, const std::optional<Vec3>&) override {}
  void samples(const PlannedStep&, const std::vector<instruments::MagSample>&) override {}
  void step_completed(const PlannedStep&, const std::optional<Vec3>&) override {}
  void step_failed(const PlannedStep&, const std::string&) override {}
  void event(common::EventKind event_kind, const std::string& message) override {
    const std::string kind = common::to_string(event_kind);
    events.emplace_back(kind, message);
  }
  void environment(double celsius, const std::string& message) override {
    temperatures.push_back(celsius);
    event(common::EventKind::environment, message);
  }
  void progress(const Progress& p) override { seen.push_back({clock_.now_s(), p}); }
  std::vector<double> temperatures;

 private:
  instruments::Clock& clock_;
};

// Runs `plan` and returns the lab time it took, checking the ETA all along: at every progress
// report, the lab time still to come is the ETA within 5 % of the whole run.
double run_and_check_eta(const Plan& plan, const InstrumentTiming& timing) {
  Bench b;
  Watch watch(*b.clock);
  RunOptions o;
  o.assume_yes = true;
  o.timing = timing;
  const double t0 = b.clock->now_s();
  const auto r = run_plan(plan, b.bench(), watch, o);
  EXPECT_EQ(r.outcome, RunOutcome::completed) << r.reason;
  const double took = b.clock->now_s() - t0;
  EXPECT_FALSE(watch.seen.empty());
  for (const auto& s : watch.seen) {
    const double left = took - (s.at_s - t0);
    EXPECT_NEAR(s.p.eta_s, left, 0.05 * took)
        << "at step " << s.p.step_index << " (" << s.p.label << ")";
  }
  return took;
}

TEST(LabTime, TheQuickRecipeTakesWhatItsEstimateSays) {
  const Plan plan = recipe("quick.json");
  const double estimate = plan.estimated_lab_time_s(in_process());
  const double took = run_and_check_eta(plan, in_process());
  EXPECT_NEAR(took, estimate, 0.05 * took) << "took " << took << " s, estimated " << estimate;
  // What the recipe states alone (38 s) leaves out the coils' settling and the safe end.
  InstrumentTiming instant = in_process();
  instant.coil_tau_s = 1e-9;
  EXPECT_LT(plan.estimated_lab_time_s(instant), 0.9 * took);
}

TEST(LabTime, AFasterBinaryCopyOfTheQuickRecipeToo) {
  Plan plan = recipe("quick.json");
  plan.sensor.format = instruments::OutputFormat::binary;
  plan.sensor.rate_hz = 20;
  // At 20 Hz the zero-field sessions' 3 s are 60 readings.
  for (auto& s : plan.steps)
    if (s.role == StepRole::zero_field) s.samples = 60;
  const double estimate = plan.estimated_lab_time_s(in_process());
  const double took = run_and_check_eta(plan, in_process());
  EXPECT_NEAR(took, estimate, 0.05 * took) << "took " << took << " s, estimated " << estimate;
}

TEST(LabTime, ThePaperRecipeTakesWhatItsEstimateSays) {
  const Plan plan = recipe("hmr2300-paper.json");
  const double estimate = plan.estimated_lab_time_s(in_process());
  const double took = run_and_check_eta(plan, in_process());
  EXPECT_NEAR(took, estimate, 0.01 * took) << "took " << took << " s, estimated " << estimate;
}

TEST(LabTime, TheFinalProgressIsCompleteWithNothingLeft) {
  Bench b;
  Watch watch(*b.clock);
  RunOptions o;
  o.assume_yes = true;
  o.timing = in_process();
  ASSERT_EQ(run_plan(recipe("quick.json"), b.bench(), watch, o).outcome, RunOutcome::completed);
  EXPECT_EQ(watch.seen.back().p.fraction, 1.0);
  EXPECT_EQ(watch.seen.back().p.eta_s, 0.0);
}

Plan with_prompt(const std::string& message) {
  Plan plan = recipe("quick.json");
  PlannedStep prompt;
  prompt.kind = StepKind::prompt;
  prompt.label = "prompt: " + message;
  prompt.message = message;
  plan.steps.insert(plan.steps.begin(), prompt);
  for (std::size_t i = 0; i < plan.steps.size(); ++i) plan.steps[i].index = i;
  return plan;
}

TEST(Prompt, AnAnswerIsRecordedWithWhoAnsweredWhenAndWhat) {
  Bench b;
  Watch watch(*b.clock);
  RunOptions o;
  o.timing = in_process();
  std::string asked;
  o.ask = [&](const std::string& m) {
    asked = m;
    return PromptAnswer{true, "fixture tightened", "Grace", "2024-05-01T10:00:00.000Z"};
  };
  const auto r = run_plan(with_prompt("Mount the sensor"), b.bench(), watch, o);
  EXPECT_EQ(r.outcome, RunOutcome::completed) << r.reason;
  EXPECT_EQ(asked, "Mount the sensor");
  ASSERT_FALSE(watch.events.empty());
  EXPECT_EQ(watch.events.front().first, "prompt");
  EXPECT_EQ(watch.events.front().second,
            "Mount the sensor (answered by Grace at 2024-05-01T10:00:00.000Z: fixture tightened)");
}

TEST(Prompt, ADeclineSaysWhoDeclined) {
  Bench b;
  Watch watch(*b.clock);
  RunOptions o;
  o.ask = [](const std::string&) { return PromptAnswer{false, "q", "Grace", ""}; };
  const auto r = run_plan(with_prompt("Mount the sensor"), b.bench(), watch, o);
  EXPECT_EQ(r.outcome, RunOutcome::aborted);
  EXPECT_EQ(r.reason, "the operator declined: Mount the sensor (declined by Grace)");
}

TEST(Prompt, AStopWhileThePromptWaitsIsThatStopWithItsReason) {
  Bench b;
  Watch watch(*b.clock);
  std::atomic<bool> stop{false};
  RunOptions o;
  o.stop_requested = &stop;
  o.stop_reason = [] {
    return std::string("stopped by the operator from the station (Abort by Ada)");
  };
  o.ask = [&](const std::string&) {
    stop = true;  // Abort pressed while the dialog was open
    return PromptAnswer{};
  };
  const auto r = run_plan(with_prompt("Mount the sensor"), b.bench(), watch, o);
  EXPECT_EQ(r.outcome, RunOutcome::aborted);
  EXPECT_EQ(r.reason, "stopped by the operator from the station (Abort by Ada)");
  EXPECT_EQ(watch.events.back().first, "safe-state");
}

TEST(Prompt, TemperaturesAreReadInTheWaysPeopleWriteThem) {
  EXPECT_EQ(parse_temperature_C("22.5"), 22.5);
  EXPECT_EQ(parse_temperature_C("22,5"), 22.5);
  EXPECT_EQ(parse_temperature_C(" 22.5 C"), 22.5);
  EXPECT_EQ(parse_temperature_C("22.5 °C"), 22.5);
  EXPECT_EQ(parse_temperature_C("-3degC"), -3.0);
  for (const char* bad : {"", "warm", "22.5 K", "22.5 F", "295", "-41", "nan", "inf", "22 5"})
    EXPECT_FALSE(parse_temperature_C(bad)) << bad;
  const PromptAnswer a{true, "21,75", "Grace", "2024-05-01T10:00:00.000Z"};
  const std::string text = ambient_temperature_event(21.75, a);
  EXPECT_EQ(text, "ambient temperature 21.75 °C (answered by Grace at 2024-05-01T10:00:00.000Z)");
}

Plan with_temperature_prompt() {
  Plan plan = with_prompt("Read the thermometer");
  plan.steps.front().record = kAmbientTemperature;
  return plan;
}

TEST(Prompt, ARecordingPromptAsksAgainUntilTheAnswerIsATemperatureAndLogsIt) {
  Bench b;
  Watch watch(*b.clock);
  RunOptions o;
  o.timing = in_process();
  std::vector<std::string> asked;
  const std::vector<std::string> answers{"warm", "22,4 °C"};
  o.ask = [&](const std::string& m) {
    asked.push_back(m);
    return PromptAnswer{true, answers.at(asked.size() - 1), "Grace", "2024-05-01T10:00:00.000Z"};
  };
  const auto r = run_plan(with_temperature_prompt(), b.bench(), watch, o);
  EXPECT_EQ(r.outcome, RunOutcome::completed) << r.reason;
  ASSERT_EQ(asked.size(), 2u);
  EXPECT_EQ(asked[0], "Read the thermometer [answer: the ambient temperature in °C]");
  ASSERT_GE(watch.events.size(), 3u);
  EXPECT_EQ(watch.events[0].first, "warning");
  EXPECT_EQ(watch.events[0].second, "'warm' is not a temperature in °C; asked again");
  EXPECT_EQ(watch.events[1].first, "prompt");
  EXPECT_EQ(watch.events[2].first, "environment");
  EXPECT_EQ(watch.events[2].second,
            "ambient temperature 22.4 °C (answered by Grace at 2024-05-01T10:00:00.000Z)");
  EXPECT_EQ(watch.temperatures, std::vector<double>{22.4});
}

TEST(Prompt, AnAnswerThatNeverReadsLetsTheRunGoOnWithoutATemperature) {
  Bench b;
  Watch watch(*b.clock);
  RunOptions o;
  o.timing = in_process();
  int asked = 0;
  o.ask = [&](const std::string&) {
    ++asked;
    return PromptAnswer{true, "", "Grace", ""};
  };
  const auto r = run_plan(with_temperature_prompt(), b.bench(), watch, o);
  EXPECT_EQ(r.outcome, RunOutcome::completed) << r.reason;
  EXPECT_EQ(asked, 3);
  for (const auto& [kind, message] : watch.events) EXPECT_NE(kind, "environment") << message;
  bool said = false;
  for (const auto& [kind, message] : watch.events)
    said = said || (kind == "warning" && message.find("was not recorded") != std::string::npos);
  EXPECT_TRUE(said);
}

}  // namespace
}  // namespace hb::sequencer
