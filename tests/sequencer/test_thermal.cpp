// Recipes with temperature: how a temperature step expands, what bench check predicts for its
// soaks, and thermal runs on the in-process simulated bench with its chamber (virtual clock).
#include <gtest/gtest.h>

#include <atomic>
#include <cmath>
#include <functional>
#include <memory>
#include <string>
#include <vector>

#include "hb/instruments/clock.hpp"
#include "hb/sequencer/recipe.hpp"
#include "hb/sequencer/run.hpp"
#include "hb/sim/chamber_model.hpp"
#include "hb/sim/sim_instruments.hpp"

namespace hb::sequencer {
namespace {

std::string thermal_recipe(const std::string& plateaus, const std::string& extra = "") {
  return R"({"recipe": "t", "format_version": 1,
    "sensor": {"model": "HMR2300R", "rate_hz": 10, "format": "ascii"},
    "defaults": {"settle_s": 1, "samples": 10},
    "steps": [{"temperature": {"plateaus_C": )" +
         plateaus + R"(, "ramp_C_per_min": 2,
      "soak": {"within_C": 0.3, "stable_min": 10, "dut_lag_min": 15}, )" +
         extra + R"(
      "steps": [{"zero_field": {"sessions": 1}},
                {"axis_sweep": {"axes": ["x", "y", "z"], "levels_nT": [1000, 2000]}}]}}]})";
}

bool has_text(const std::string& s, const std::string& part) {
  return s.find(part) != std::string::npos;
}

TEST(TemperatureStep, EachPlateauIsItsSoakThenTheStepsTaggedWithIt) {
  const Plan plan = load_recipe_text(thermal_recipe("[-20, 20, 60]"), "t.json");
  constexpr int kPer = 8;  // the soak, a zero-field session, six sweep dwells
  ASSERT_EQ(plan.steps.size(), 3u * kPer);
  const double setpoints[] = {-20.0, 20.0, 60.0};
  const double from[] = {23.0, -20.0, 20.0};  // the room first, then the plateau before
  for (int k = 0; k < 3; ++k) {
    const PlannedStep& soak = plan.steps[static_cast<std::size_t>(kPer * k)];
    ASSERT_TRUE(soak.soak) << soak.label;
    EXPECT_EQ(soak.kind, StepKind::wait);  // stored as a wait
    EXPECT_EQ(soak.soak->setpoint_C, setpoints[k]);
    EXPECT_EQ(soak.soak->from_C, from[k]);
    EXPECT_EQ(soak.soak->within_C, 0.3);
    EXPECT_EQ(soak.soak->stable_s, 600.0);
    EXPECT_EQ(soak.soak->dut_lag_s, 900.0);
    for (int i = 0; i < kPer; ++i) {
      const PlannedStep& s = plan.steps[static_cast<std::size_t>(kPer * k + i)];
      EXPECT_EQ(s.plateau, k);
      EXPECT_EQ(s.plateau_C, setpoints[k]);
    }
    EXPECT_FALSE(plan.steps[static_cast<std::size_t>(kPer * k + 1)].soak);
  }
  EXPECT_EQ(plan.steps[1].label, "zero field, session 1/1 @ -20 °C");
  // Zero-field sessions are numbered across the plan: one per plateau here.
  EXPECT_EQ(plan.steps[2 * kPer + 1].session, 2);
  EXPECT_EQ(plan.steps[2 * kPer + 2].label, "x = 1000 nT @ 60 °C");
}

TEST(TemperatureStep, APlateauBeyondTheSensorsOperatingRangeIsRefused) {
  try {
    load_recipe_text(thermal_recipe("[-20, 90]"), "t.json");
    FAIL() << "accepted";
  } catch (const RecipeError& e) {
    EXPECT_TRUE(has_text(e.what(), "plateaus_C[1]")) << e.what();
    EXPECT_TRUE(has_text(e.what(), "outside the sensor's operating range, -40..85 °C")) << e.what();
  }
}

TEST(TemperatureStep, ATemperatureStepCannotHoldAnother) {
  const std::string text = R"({"recipe": "t", "format_version": 1,
    "sensor": {"model": "HMR2300R", "rate_hz": 10, "format": "ascii"},
    "steps": [{"temperature": {"plateaus_C": [0], "steps": [
      {"temperature": {"plateaus_C": [10], "steps": [{"wait": {"seconds": 1}}]}}]}}]})";
  try {
    load_recipe_text(text, "t.json");
    FAIL() << "accepted";
  } catch (const RecipeError& e) {
    EXPECT_TRUE(has_text(e.what(), "cannot hold another")) << e.what();
  }
}

// The soak's estimate from its parts: a ramp of 43 °C at 2 °C/min; behind it a first-order
// lag of tau trails by rate × tau (4 °C at 120 s), which decays into the ±0.3 °C band in
// tau·ln(4 / 0.3); then the stable 10 min and the DUT's 15 min.
TEST(TemperatureStep, TheSoaksEstimateIsRampLagStableAndAllowance) {
  const Plan plan = load_recipe_text(thermal_recipe("[-20]"), "t.json");
  const double tau_s = 120.0;
  const double expected = 43.0 / 2.0 * 60.0 + tau_s * std::log(4.0 / 0.3) + 600.0 + 900.0;
  EXPECT_NEAR(soak_time_s(*plan.steps[0].soak, tau_s), expected, 1e-9);
  InstrumentTiming timing;
  timing.chamber_tau_s = tau_s;
  const auto estimate = estimate_lab_time(plan, timing);
  EXPECT_NEAR(estimate.steps_s[0], expected, 1e-9);
  // The end brings the chamber back from -20 °C to the room (23 °C) before it stops.
  Plan without = plan;  // the same steps, the soak a plain wait
  without.steps[0].soak.reset();
  const auto no_chamber = estimate_lab_time(without, timing);
  EXPECT_NEAR(estimate.end_s - no_chamber.end_s, chamber_return_s(-20.0, 23.0, 2.0, tau_s), 1e-6);
}

struct ThermalBench {
  explicit ThermalBench(sim::SimConfig config = {}) : world(with_quiet_chamber(config), *clock) {}
  static sim::SimConfig with_quiet_chamber(sim::SimConfig c) {
    c.chamber.noise_C = 0.0;
    return c;
  }
  std::unique_ptr<instruments::Clock> clock = instruments::make_virtual_clock();
  sim::SimWorld world;
  sim::SimCoilController coil{world};
  sim::SimMagnetometer mag{world};
  sim::SimPowerSwitch power{world};
  sim::SimChamber chamber{world.chamber, {-40.0, 85.0}};
  Instruments instruments(bool with_chamber = true) {
    return {coil, mag, &power, *clock, with_chamber ? &chamber : nullptr};
  }
};

class ThermalObserver : public RunObserver {
 public:
  std::function<void(const PlannedStep&, const SoakProgress&)> on_soak;
  std::vector<std::pair<std::string, std::string>> events;
  std::vector<std::size_t> completed;
  struct Temperature {
    std::size_t step;
    int plateau;
    double air_C, dut_C;
  };
  std::vector<Temperature> temperatures;
  std::size_t soak_polls = 0;

  void step_started(const PlannedStep&, const std::optional<Vec3>&) override {}
  void samples(const PlannedStep&, const std::vector<instruments::MagSample>&) override {}
  void step_completed(const PlannedStep& s, const std::optional<Vec3>&) override {
    completed.push_back(s.index);
  }
  void step_failed(const PlannedStep&, const std::string&) override {}
  void event(common::EventKind kind, const std::string& message) override {
    events.emplace_back(common::to_string(kind), message);
  }
  void progress(const Progress&) override {}
  void soak_progress(const PlannedStep& s, const SoakProgress& p) override {
    ++soak_polls;
    if (on_soak) on_soak(s, p);
  }
  void dwell_temperature(const PlannedStep& s, double air_C, double dut_C) override {
    temperatures.push_back({s.index, s.plateau, air_C, dut_C});
  }
  std::vector<std::string> messages(const std::string& kind) const {
    std::vector<std::string> out;
    for (const auto& e : events)
      if (e.first == kind) out.push_back(e.second);
    return out;
  }
};

TEST(ThermalRun, EveryPlateauIsReachedBeforeItsDwellsAndTheEndStopsTheChamberAtTheRoom) {
  const Plan plan = load_recipe_text(thermal_recipe("[-20, 40]"), "t.json");
  ThermalBench b;
  ThermalObserver obs;
  const RunResult r = run_plan(plan, b.instruments(), obs, RunOptions{});
  ASSERT_EQ(r.outcome, RunOutcome::completed) << r.reason;
  const auto plateaus = obs.messages("environment");
  ASSERT_EQ(plateaus.size(), 2u);
  EXPECT_TRUE(has_text(plateaus[0], "plateau 1/2: chamber at -20.0 °C")) << plateaus[0];
  EXPECT_TRUE(has_text(plateaus[1], "plateau 2/2: chamber at 40.0 °C")) << plateaus[1];
  // Seven dwells per plateau, each at its plateau: the DUT had its allowance after the air.
  ASSERT_EQ(obs.temperatures.size(), 14u);
  for (const auto& t : obs.temperatures) {
    const double plateau = t.plateau == 0 ? -20.0 : 40.0;
    EXPECT_NEAR(t.air_C, plateau, 0.3) << "step " << t.step;
    EXPECT_NEAR(t.dut_C, plateau, 0.3) << "step " << t.step;
  }
  EXPECT_EQ(b.world.chamber.setpoint_C(), 23.0);
  EXPECT_FALSE(b.world.chamber.status().running);
  EXPECT_NEAR(b.world.chamber.air_C(b.clock->now_s()), 23.0, kChamberSafeBand_C);
  const auto safe = obs.messages("safe-state");
  ASSERT_EQ(safe.size(), 2u);
  EXPECT_TRUE(has_text(safe[0], "chamber: setpoint 23.0 °C")) << safe[0];
  EXPECT_TRUE(has_text(safe[0], "stopped")) << safe[0];
  EXPECT_EQ(obs.events.back().first, "safe-state");
}

TEST(ThermalRun, TheConfiguredSafeTemperatureIsWhereTheEndLeavesIt) {
  const Plan plan = load_recipe_text(thermal_recipe("[0]"), "t.json");
  ThermalBench b;
  ThermalObserver obs;
  RunOptions options;
  options.chamber_safe_C = 18.0;
  ASSERT_EQ(run_plan(plan, b.instruments(), obs, options).outcome, RunOutcome::completed);
  EXPECT_EQ(b.world.chamber.setpoint_C(), 18.0);
  EXPECT_FALSE(b.world.chamber.status().running);
}

TEST(ThermalRun, PlateausWithoutAChamberAreRefusedBeforeAnythingMoves) {
  const Plan plan = load_recipe_text(thermal_recipe("[0]"), "t.json");
  ThermalBench b;
  ThermalObserver obs;
  const RunResult r = run_plan(plan, b.instruments(false), obs, RunOptions{});
  EXPECT_EQ(r.outcome, RunOutcome::failed);
  EXPECT_TRUE(has_text(r.reason, "no chamber is configured")) << r.reason;
  EXPECT_TRUE(obs.completed.empty());
}

TEST(ThermalRun, AnAlarmDuringTheSoakFailsTheRunAndLeavesTheChamberStopped) {
  const Plan plan = load_recipe_text(thermal_recipe("[-20]"), "t.json");
  ThermalBench b;
  ThermalObserver obs;
  obs.on_soak = [&](const PlannedStep&, const SoakProgress& p) {
    if (p.phase == "stabilising" || p.phase == "stable")
      b.world.chamber.latch_alarm(static_cast<std::uint16_t>(instruments::ChamberAlarm::door_open));
  };
  const RunResult r = run_plan(plan, b.instruments(), obs, RunOptions{});
  EXPECT_EQ(r.outcome, RunOutcome::failed);
  EXPECT_TRUE(has_text(r.reason, "chamber alarm during the soak at -20.0 °C: door open"))
      << r.reason;
  EXPECT_FALSE(b.world.chamber.status().running);
  EXPECT_TRUE(obs.completed.empty());
}

TEST(ThermalRun, AnAbortMidSoakStillBringsTheChamberBackAndStopsIt) {
  const Plan plan = load_recipe_text(thermal_recipe("[60]"), "t.json");
  ThermalBench b;
  ThermalObserver obs;
  std::atomic<bool> stop{false};
  obs.on_soak = [&](const PlannedStep&, const SoakProgress& p) {
    if (p.reading.air_C > 50.0) stop = true;
  };
  RunOptions options;
  options.stop_requested = &stop;
  const RunResult r = run_plan(plan, b.instruments(), obs, options);
  EXPECT_EQ(r.outcome, RunOutcome::aborted);
  EXPECT_EQ(b.world.chamber.setpoint_C(), 23.0);
  EXPECT_FALSE(b.world.chamber.status().running);
  EXPECT_NEAR(b.world.chamber.air_C(b.clock->now_s()), 23.0, kChamberSafeBand_C);
}

TEST(ThermalRun, AResumeInsideAPlateauSoaksItAgainFirst) {
  const Plan plan = load_recipe_text(thermal_recipe("[-20, 40]"), "t.json");
  ThermalBench b;  // a fresh bench: the chamber stopped at the room, as after a restart
  ThermalObserver obs;
  RunOptions options;
  options.first_step = 11;  // x = 2000 nT of plateau 2 (soak 8, zero field 9, x = 1000 10)
  const RunResult r = run_plan(plan, b.instruments(), obs, options);
  ASSERT_EQ(r.outcome, RunOutcome::completed) << r.reason;
  const auto warnings = obs.messages("warning");
  ASSERT_EQ(warnings.size(), 1u);
  EXPECT_TRUE(has_text(warnings[0], "resumed inside plateau 2")) << warnings[0];
  // The soak again is not a recorded step: only the resumed dwell completes.
  EXPECT_EQ(obs.completed, (std::vector<std::size_t>{11, 12, 13, 14, 15}));
  ASSERT_EQ(obs.temperatures.size(), 5u);
  for (const auto& t : obs.temperatures) EXPECT_NEAR(t.dut_C, 40.0, 0.3);
}

}  // namespace
}  // namespace hb::sequencer
