// Prints the figures of docs/calibration.md "What the budget is checked against": the paper
// procedure run SEEDS times (default 200) on the in-process simulated bench through the bench
// library (store, analysis, documents) for the default sensor and one of different truth,
// validated in the sweeps' session (recipes/hmr2300-paper.json) and after a fresh power-up
// (recipes/hmr2300-floor.json). Per case: the validation RMS error per axis of the calibration,
// of the truth (the floor) and of the paper's estimator; the coverage of U for the parameters
// and for the validation errors; the predicted σ (bench check --json) against the spread of
// the errors. Everything comes from the calibration documents a user gets.
//
//   BUILD_TARGETS=calibration_floor scripts/build.sh && build/bin/calibration_floor 200
#include <unistd.h>

#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <iostream>
#include <string>

#include <fmt/format.h>
#include <nlohmann/json.hpp>

#include "hb/analysis/analyse.hpp"
#include "hb/app/plan_summary.hpp"
#include "hb/app/session.hpp"
#include "hb/calib/calibration.hpp"
#include "hb/calib/fit.hpp"
#include "hb/report/report.hpp"

namespace {

using hb::calib::Mat3;
using hb::calib::Vec3;
using nlohmann::json;

struct Sensor {
  std::string name;
  json sim;  // the configuration's sim.sensor object
  Vec3 B0;
  Mat3 b_ij, A;
};

Sensor default_sensor() {
  // docs/simulation.md: the paper's eq. 11, b_i split evenly over j.
  Sensor s{"default", json::object(), {}, {}, {}};
  s.B0 << -622.685, 1320.20, -444.481;
  for (int j = 0; j < 3; ++j) s.b_ij.col(j) = Vec3(-10.4907, -38.4925, -11.0261) / 3.0;
  s.A << 0.9599, -0.0209, -0.0065, 0.0020, 0.9476, -0.0040, 0.0011, 0.0561, 0.9657;
  return s;
}

Sensor own_sensor() {
  Sensor s{"own", json::object(), {}, {}, {}};
  s.B0 << 1500.0, -300.0, 820.0;
  s.b_ij << -6.0, 3.0, -9.0, 8.0, -2.0, 4.0, 1.0, 7.0, -11.0;
  s.A << 1.03, 0.012, -0.025, -0.018, 0.97, 0.031, 0.022, -0.04, 1.01;
  auto rows = [](const Mat3& m) {
    json r = json::array();
    for (int i = 0; i < 3; ++i) r.push_back({m(i, 0), m(i, 1), m(i, 2)});
    return r;
  };
  s.sim = {{"serial", "SIM-OWN-7"},   {"B0_nT", {s.B0(0), s.B0(1), s.B0(2)}},
           {"b_ij_nT", rows(s.b_ij)}, {"A", rows(s.A)},
           {"noise_nT", 8.0},         {"session_sigma_nT", 5.0}};
  return s;
}

Vec3 vec(const json& j) { return {j[0].get<double>(), j[1].get<double>(), j[2].get<double>()}; }
double num(const json& j) { return j.is_null() ? NAN : j.get<double>(); }

struct Tally {
  double in = 0, n = 0;
  void add(double e, double U) {
    n += 1;
    in += std::abs(e) <= U ? 1 : 0;
  }
  double pct() const { return 100.0 * in / n; }
};

void run_case(const std::string& recipe_name, const Sensor& sensor, int seeds,
              const std::filesystem::path& dir) {
  using namespace hb::analysis;
  using namespace hb::report;
  using namespace hb::app;
  using namespace hb::common;
  const RecipeFile recipe = load_recipe(std::string(HB_SOURCE_DIR) + "/recipes/" + recipe_name);
  Configuration config;
  config.sim = {{"sensor", sensor.sim}};
  const json predicted = plan_summary(recipe, config)["predicted"];
  const std::string db = (dir / (recipe_name + "-" + sensor.name + ".db")).string();
  auto store = open_store(db);
  const auto oracle =
      hb::calib::Calibration::from_b_ij(hb::calib::Model::paper, sensor.B0, sensor.b_ij, sensor.A);
  Tally cB0, cb, cA, cv;
  double z2B0 = 0, z2b = 0, z2A = 0;
  Vec3 ms = Vec3::Zero(), ms_oracle = Vec3::Zero(), ms_paper = Vec3::Zero();
  double vectors = 0;
  std::string kind;
  for (int seed = 1; seed <= seeds; ++seed) {
    NewRun run;
    run.config = config;
    run.instruments.seed = static_cast<std::uint64_t>(seed);
    run.db_path = db;
    RunHooks hooks;
    hooks.assume_yes = true;
    const RunEnd end = run_recipe(store, recipe, run, hooks);
    if (end.status != hb::common::RunStatus::completed) {
      std::cerr << "seed " << seed << ": " << hb::common::to_string(end.status) << ": "
                << end.reason << "\n";
      std::exit(1);
    }
    const json doc = render_json(build_report(store, end.run_id, "paper"));
    const json& p = doc["parameters"];
    const json& U = doc["expanded_uncertainties"];
    const json& u_pred = predicted["uncertainties"];
    for (std::size_t i = 0; i < 3; ++i) {
      const double e0 = p["B0_nT"][i].get<double>() - sensor.B0(static_cast<int>(i));
      cB0.add(e0, num(U["B0_nT"][i]));
      z2B0 += std::pow(e0 / u_pred["B0_nT"][i].get<double>(), 2);
      for (std::size_t j = 0; j < 3; ++j) {
        const int a = static_cast<int>(i), b = static_cast<int>(j);
        const double eb = p["b_ij_nT"][i][j].get<double>() - sensor.b_ij(a, b);
        const double eA = p["A"][i][j].get<double>() - sensor.A(a, b);
        cb.add(eb, num(U["b_ij_nT"][i][j]));
        cA.add(eA, num(U["A"][i][j]));
        z2b += std::pow(eb / u_pred["b_ij_nT"][i][j].get<double>(), 2);
        z2A += std::pow(eA / u_pred["A"][i][j].get<double>(), 2);
      }
    }
    kind = doc["validation"]["kind"].get<std::string>();
    for (const auto& v : doc["validation"]["vectors"]) {
      const Vec3 e = vec(v["error_nT"]);
      for (int k = 0; k < 3; ++k) cv.add(e(k), num(v["U_nT"][static_cast<std::size_t>(k)]));
      ms += e.cwiseAbs2();
      ms_oracle += (oracle.correct(vec(v["measured_nT"])) - vec(v["true_nT"])).cwiseAbs2();
      vectors += 1;
    }
    // The paper's estimator on the same stored dwells: its validation errors.
    std::vector<hb::calib::Observation> obs;
    for (const auto& d : recorded_dwells(store, end.run_id)) obs.push_back(d.observation);
    hb::calib::FitOptions paper_way;
    paper_way.estimator = hb::calib::Estimator::paper;
    const auto paper = hb::calib::fit(hb::calib::Model::paper, obs, paper_way).calibration;
    for (const auto& o : obs)
      if (o.role == hb::calib::Role::validation)
        ms_paper += (paper.correct(o.stats.mean_nT) - o.applied_nT).cwiseAbs2();
  }
  const Vec3 rms = (ms / vectors).cwiseSqrt(), floor = (ms_oracle / vectors).cwiseSqrt();
  const Vec3 rms_paper = (ms_paper / vectors).cwiseSqrt();
  const double m = static_cast<double>(seeds);
  fmt::print(
      "{:<20} {:<8} {:<23} | rms {:5.2f} {:5.2f} {:5.2f} | floor {:5.2f} {:5.2f} {:5.2f} | "
      "paper estimator {:5.2f} {:5.2f} {:5.2f} | predicted rms {:5.2f} {:5.2f} {:5.2f} floor "
      "{:5.2f} "
      "{:5.2f} {:5.2f} | coverage % B0 "
      "{:5.1f} b_ij {:5.1f} A {:5.1f} validation {:5.1f} | rms z B0 {:4.2f} b_ij {:4.2f} A "
      "{:4.2f}\n",
      recipe_name, sensor.name, kind, rms(0), rms(1), rms(2), floor(0), floor(1), floor(2),
      rms_paper(0), rms_paper(1), rms_paper(2), predicted["validation_rms_nT"][0].get<double>(),
      predicted["validation_rms_nT"][1].get<double>(),
      predicted["validation_rms_nT"][2].get<double>(), predicted["floor_rms_nT"][0].get<double>(),
      predicted["floor_rms_nT"][1].get<double>(), predicted["floor_rms_nT"][2].get<double>(),
      cB0.pct(), cb.pct(), cA.pct(), cv.pct(), std::sqrt(z2B0 / (3 * m)), std::sqrt(z2b / (9 * m)),
      std::sqrt(z2A / (9 * m)));
}

}  // namespace

int main(int argc, char** argv) {
  const int seeds = argc > 1 ? std::atoi(argv[1]) : 200;
  if (seeds < 2) {
    std::cerr << "usage: calibration_floor [SEEDS >= 2]\n";
    return 2;
  }
  const auto dir = std::filesystem::temp_directory_path() /
                   ("calibration_floor-" + std::to_string(static_cast<long>(::getpid())));
  std::filesystem::create_directories(dir);
  fmt::print("{} seeds per case; rms and floor per axis in nT; U at 95 %\n", seeds);
  for (const auto& sensor : {default_sensor(), own_sensor()})
    for (const char* recipe : {"hmr2300-paper.json", "hmr2300-floor.json"})
      run_case(recipe, sensor, seeds, dir);
  std::filesystem::remove_all(dir);
  return 0;
}
