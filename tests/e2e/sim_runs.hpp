#pragma once
// A recipe's plan run in process on the simulated bench (virtual clock), its dwells returned as
// the fits see them: the Monte-Carlo checks run a hundred or more of these, each ~0.1 s.
#include <gtest/gtest.h>

#include <map>
#include <vector>

#include "hb/calib/fit.hpp"
#include "hb/calib/step_stats.hpp"
#include "hb/instruments/sensor_catalog.hpp"
#include "hb/sequencer/run.hpp"
#include "hb/sim/sim_instruments.hpp"

namespace hb::e2e {

// Keeps each dwell's valid samples in memory, as the store would.
class Collector final : public sequencer::RunObserver {
 public:
  std::map<std::size_t, std::vector<calib::Vec3>> valid;
  void step_started(const sequencer::PlannedStep&, const std::optional<sequencer::Vec3>&) override {
  }
  void samples(const sequencer::PlannedStep& s,
               const std::vector<instruments::MagSample>& batch) override {
    for (const auto& m : batch)
      if (m.valid) valid[s.index].emplace_back(m.field_nT[0], m.field_nT[1], m.field_nT[2]);
  }
  void step_completed(const sequencer::PlannedStep&,
                      const std::optional<sequencer::Vec3>&) override {}
  void step_failed(const sequencer::PlannedStep&, const std::string& reason) override {
    ADD_FAILURE() << reason;
  }
  void event(common::EventKind, const std::string&) override {}
  void progress(const sequencer::Progress&) override {}
};

// The completed dwells of `plan` run on the simulated bench of `config`, with their roles,
// zero-field sessions, power sessions and plan indices.
inline std::vector<calib::Observation> run_on_sim(const sequencer::Plan& plan,
                                                  const sim::SimConfig& config) {
  auto clock = instruments::make_virtual_clock();
  sim::SimWorld world(config, *clock);
  sim::SimCoilController coil(world);
  sim::SimMagnetometer mag(world);
  sim::SimPowerSwitch power(world);
  Collector collector;
  const auto result = sequencer::run_plan(plan, {coil, mag, &power, *clock}, collector, {});
  EXPECT_EQ(result.outcome, sequencer::RunOutcome::completed) << result.reason;
  std::vector<calib::Observation> obs;
  for (const auto& s : plan.steps) {
    const auto role = sequencer::calib_role(s.role);
    if (s.kind != sequencer::StepKind::dwell || !role) continue;
    calib::Observation o;
    o.role = *role;
    o.applied_nT = {s.field_nT[0], s.field_nT[1], s.field_nT[2]};
    o.stats = calib::step_stats(collector.valid[s.index]);
    o.session = s.session;
    o.power_session = s.power_session;
    o.step = static_cast<int>(s.index);
    obs.push_back(o);
  }
  std::vector<calib::StepStats*> stats;
  for (auto& o : obs) stats.push_back(&o.stats);
  calib::account_for_rounding(stats,
                              config.sensor.quantize ? instruments::kHmr2300.nT_per_count : 0.0);
  return obs;
}

// The simulated sensor's truth as the calibration library's parameters.
struct TrueParameters {
  calib::Vec3 B0_nT;
  calib::Mat3 b_ij_nT;
  calib::Mat3 A;
};

inline TrueParameters true_parameters(const sim::SensorTruth& t) {
  TrueParameters p;
  for (int i = 0; i < 3; ++i) {
    p.B0_nT(i) = t.B0_nT[static_cast<std::size_t>(i)];
    for (int j = 0; j < 3; ++j) {
      p.b_ij_nT(i, j) = t.b_ij_nT[static_cast<std::size_t>(i)][static_cast<std::size_t>(j)];
      p.A(i, j) = t.A[static_cast<std::size_t>(i)][static_cast<std::size_t>(j)];
    }
  }
  return p;
}

}  // namespace hb::e2e
