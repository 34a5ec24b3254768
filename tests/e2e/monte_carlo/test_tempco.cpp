// Monte-Carlo over seeds of the shipped thermal recipe on the simulated bench with its chamber
// (docs/calibration.md "Temperature"): each seed hides its own temperature coefficients in the
// sensor; the fit of the plateaus' calibrations must find every one, with expanded
// uncertainties within the recipe's targets that cover the truth at 95 %, and the temperature
// model must correct each plateau's validation vectors to within 1.3× the floor that the true
// parameters at that temperature give.
#include <gtest/gtest.h>

#include <cmath>
#include <map>
#include <random>
#include <string>
#include <vector>

#include "hb/calib/fit.hpp"
#include "hb/calib/step_stats.hpp"
#include "hb/calib/tempco.hpp"
#include "hb/calib/uncertainty.hpp"
#include "hb/instruments/sensor_catalog.hpp"
#include "hb/sequencer/recipe.hpp"
#include "hb/sequencer/run.hpp"
#include "hb/sim/chamber_model.hpp"
#include "hb/sim/sim_instruments.hpp"

namespace hb::e2e::thermal {
namespace {

constexpr int kSeeds = 100;
constexpr double kCoverage = 0.95;
// 100 seeds × 6 coefficients = 600 Bernoulli trials of p = 0.95: σ = √(p(1−p)/600) = 0.89 %,
// so the ±3 % asked for is 3.4 σ, a false alarm in 7 of 10 000 runs.
constexpr int kTrials = kSeeds * 6;
const double kCoverageSigma = std::sqrt(kCoverage * (1.0 - kCoverage) / kTrials);
constexpr double kCoverageTolerance = 0.03;
// The recipe's targets (recipes/hmr2300-thermal.json).
constexpr double kMaxOffsetU_nT_per_C = 0.1;
constexpr double kMaxScaleU_ppm_per_C = 2.0;

class ThermalCollector final : public sequencer::RunObserver {
 public:
  std::map<std::size_t, std::vector<calib::Vec3>> valid;
  std::map<std::size_t, double> dut_C;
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
  void dwell_temperature(const sequencer::PlannedStep& s, double, double dut) override {
    dut_C[s.index] = dut;
  }
};

struct PlateauData {
  std::vector<calib::Observation> obs;
  double dut_sum_C = 0.0;
  int dwells = 0;
};

// The plan run on the simulated bench with its chamber; the dwells of each plateau.
std::map<int, PlateauData> run_thermal(const sequencer::Plan& plan, const sim::SimConfig& config) {
  auto clock = instruments::make_virtual_clock();
  sim::SimWorld world(config, *clock);
  sim::SimCoilController coil(world);
  sim::SimMagnetometer mag(world);
  sim::SimPowerSwitch power(world);
  sim::SimChamber chamber(world.chamber, {-40.0, 85.0});
  ThermalCollector c;
  const auto result =
      sequencer::run_plan(plan, {coil, mag, &power, *clock, &chamber}, c, sequencer::RunOptions{});
  EXPECT_EQ(result.outcome, sequencer::RunOutcome::completed) << result.reason;
  std::map<int, PlateauData> out;
  for (const auto& s : plan.steps) {
    const auto role = sequencer::calib_role(s.role);
    if (s.kind != sequencer::StepKind::dwell || !role) continue;
    calib::Observation o;
    o.role = *role;
    o.applied_nT = {s.field_nT[0], s.field_nT[1], s.field_nT[2]};
    o.stats = calib::step_stats(c.valid[s.index]);
    o.session = s.session;
    o.power_session = s.power_session;
    o.step = static_cast<int>(s.index);
    PlateauData& p = out[s.plateau];
    p.obs.push_back(o);
    p.dut_sum_C += c.dut_C.at(s.index);
    ++p.dwells;
  }
  for (auto& [k, p] : out) {
    std::vector<calib::StepStats*> stats;
    for (auto& o : p.obs) stats.push_back(&o.stats);
    calib::account_for_rounding(stats, instruments::kHmr2300.nT_per_count);
  }
  return out;
}

// The truth at temperature T: the simulator's equation (docs/simulation.md "The chamber").
calib::Calibration truth_at(const sim::SensorTruth& t, double T_C) {
  calib::Vec3 B0;
  calib::Mat3 b, A;
  const double dT = T_C - t.tempco.T_ref_C;
  for (int i = 0; i < 3; ++i) {
    const auto si = static_cast<std::size_t>(i);
    B0(i) = t.B0_nT[si] + t.tempco.offset_nT_per_C[si] * dT;
    for (int j = 0; j < 3; ++j) {
      const auto sj = static_cast<std::size_t>(j);
      b(i, j) = t.b_ij_nT[si][sj];
      A(i, j) = t.A[si][sj] * (1.0 + t.tempco.scale_ppm_per_C[si] * 1e-6 * dT);
    }
  }
  return calib::Calibration::from_b_ij(calib::Model::paper, B0, b, A);
}

TEST(TempcoMonteCarlo, HiddenCoefficientsAreFoundWithinTheTargetsAndCoveredAt95Percent) {
  const auto plan =
      sequencer::load_recipe_file(std::string(HB_SOURCE_DIR) + "/recipes/hmr2300-thermal.json");
  int inside = 0, trials = 0;

  double worst_offset_U = 0.0, worst_scale_U = 0.0;
  std::map<int, double> ss_model, ss_floor;
  std::map<int, int> n_vectors;
  for (int seed = 1; seed <= kSeeds; ++seed) {
    sim::SimConfig config;
    config.seed = static_cast<std::uint64_t>(seed);
    std::mt19937_64 draw(0xC0FFEEull + static_cast<std::uint64_t>(seed));
    std::uniform_real_distribution<double> offset(-3.0, 3.0), scale(-400.0, 400.0);
    for (std::size_t i = 0; i < 3; ++i) {
      config.sensor.tempco.offset_nT_per_C[i] = offset(draw);
      config.sensor.tempco.scale_ppm_per_C[i] = scale(draw);
    }
    config.sensor.tempco.T_ref_C = calib::kDefaultTRef_C;
    const auto plateaus = run_thermal(plan, config);
    ASSERT_EQ(plateaus.size(), 5u);
    std::vector<calib::PlateauCalibration> fits;
    for (const auto& [k, p] : plateaus) {
      const calib::FitResult r = calib::fit(calib::Model::paper, p.obs);
      const auto budget = calib::parameter_budget(r.calibration.A(), r.components);
      calib::PlateauCalibration pc;
      pc.temperature_C = p.dut_sum_C / p.dwells;
      pc.calibration = r.calibration;
      pc.B0_u_nT = budget.u.B0_nT;
      pc.B0_dof = budget.dof.B0_nT;
      pc.scale_u = budget.u.A.diagonal();
      pc.scale_dof = budget.dof.A.diagonal();
      fits.push_back(pc);
    }
    const calib::TempcoFit f = calib::fit_tempco(fits);
    for (int i = 0; i < 3; ++i) {
      const auto si = static_cast<std::size_t>(i);
      const double eo = f.offset_nT_per_C(i) - config.sensor.tempco.offset_nT_per_C[si];
      const double es = f.scale_ppm_per_C(i) - config.sensor.tempco.scale_ppm_per_C[si];
      // Recovered: within 3 U, beyond which even Student's t of a few dof is rarer than 1e-5.
      EXPECT_LE(std::abs(eo), 3.0 * f.offset_U(i)) << "seed " << seed << " offset " << i;
      EXPECT_LE(std::abs(es), 3.0 * f.scale_U_ppm(i)) << "seed " << seed << " scale " << i;
      inside += (std::abs(eo) <= f.offset_U(i)) + (std::abs(es) <= f.scale_U_ppm(i));

      trials += 2;
      worst_offset_U = std::max(worst_offset_U, f.offset_U(i));
      worst_scale_U = std::max(worst_scale_U, f.scale_U_ppm(i));
    }
    // Each plateau's validation vectors, corrected by the model at the plateau's temperature
    // and by the truth at it (the floor: what no calibration can remove).
    int k = 0;
    for (const auto& [plateau, p] : plateaus) {
      const double T = fits[static_cast<std::size_t>(k++)].temperature_C;
      const calib::Calibration model = f.at(T), floor = truth_at(config.sensor, T);
      for (const auto& o : p.obs) {
        if (o.role != calib::Role::validation) continue;
        ss_model[plateau] += (model.correct(o.stats.mean_nT) - o.applied_nT).squaredNorm();
        ss_floor[plateau] += (floor.correct(o.stats.mean_nT) - o.applied_nT).squaredNorm();
        ++n_vectors[plateau];
      }
    }
  }
  ASSERT_EQ(trials, kTrials);
  ASSERT_GE(kCoverageTolerance / kCoverageSigma, 3.0);
  const double coverage = static_cast<double>(inside) / trials;
  EXPECT_NEAR(coverage, kCoverage, kCoverageTolerance);
  EXPECT_LE(worst_offset_U, kMaxOffsetU_nT_per_C);
  EXPECT_LE(worst_scale_U, kMaxScaleU_ppm_per_C);
  for (const auto& [plateau, ss] : ss_model) {
    const double rms = std::sqrt(ss / (3.0 * n_vectors[plateau]));
    const double floor = std::sqrt(ss_floor[plateau] / (3.0 * n_vectors[plateau]));
    EXPECT_LE(rms, 1.3 * floor) << "plateau " << plateau;
    std::printf("plateau %d: validation rms %.2f nT, floor %.2f nT (%.2fx)\n", plateau, rms, floor,
                rms / floor);
  }
  std::printf("coverage %.1f %% of %d; worst U: offset %.3f nT/°C, scale %.2f ppm/°C\n",
              100.0 * coverage, trials, worst_offset_U, worst_scale_U);
}

}  // namespace
}  // namespace hb::e2e::thermal
