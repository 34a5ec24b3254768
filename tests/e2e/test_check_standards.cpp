// Check standards on the simulated bench: twenty runs of a check sensor set its control
// limits; a jump of its offset by 40 nT is flagged by the rule it breaks, and a calibration of
// another sensor is then refused until someone accepts it, with a reason on the record; a slow
// drift, a fraction of the chart's σ per run, is flagged by a drift rule while it is still
// inside the limits.
#include <nlohmann/json.hpp>

#include "e2e_support.hpp"

namespace hb::e2e {
namespace {

using nlohmann::json;

// The simulator's own sensor (docs/simulation.md), whose offset the tests move.
const std::vector<double> kB0_nT = {-622.685, 1320.20, -444.481};

class CheckStandards : public BenchTest {
 protected:
  // One run of quick.json (a check) on the check sensor CHK-1 with its offset moved by
  // `dx_nT` on x, seed `seed`.
  // `session_sigma_nT`: the sensor's power-up repeatability (the simulator's 3 nT by default).
  void check_run(int seed, double dx_nT, double session_sigma_nT = 3.0) {
    json config = station();
    config["sim"] = {{"sensor",
                      {{"serial", "CHK-1"},
                       {"session_sigma_nT", session_sigma_nT},
                       {"B0_nT", {kB0_nT[0] + dx_nT, kB0_nT[1], kB0_nT[2]}}}}};
    spit(dir_ / "check.json", config.dump());
    const auto r = bench("run " + quote(repo("recipes/quick.json")) +
                         " --config check.json --db bench.db --report-dir r --yes --quiet"
                         " --seed " +
                         std::to_string(seed));
    ASSERT_EQ(r.exit_code, 0) << r.err;
  }
  json station() const {
    return {{"coil", "sim"},
            {"magnetometer", "sim"},
            {"power", "coil-relay"},
            {"station", {{"check_standards", {"CHK-1"}}}}};
  }
  json chart() const {
    const auto r = bench("chart --serial CHK-1 --param B0_x_nT --db bench.db");
    EXPECT_EQ(r.exit_code, 0) << r.err;
    return json::parse(r.out);
  }
  // `gate_rules`: the chart rules that close the gate, when not the default (rule 1 alone).
  Result calibrate_other(const std::string& extra = "", const json& gate_rules = nullptr) {
    json config = station();
    if (!gate_rules.is_null()) config["station"]["gate_rules"] = gate_rules;
    config["sim"] = {{"sensor", {{"serial", "DUT-7"}}}};
    spit(dir_ / "cal.json", config.dump());
    return bench("run " + quote(repo("recipes/hmr2300-paper.json")) +
                 " --config cal.json --db bench.db --report-dir r --yes --quiet " + extra);
  }
};

TEST_F(CheckStandards, AJumpOfTheOffsetIsFlaggedAndGatesTheCalibrationOfAnotherSensor) {
  for (int i = 1; i <= 20; ++i) check_run(i, 0.0);
  json c = chart();
  EXPECT_TRUE(c["in_control"]);
  const json& p = c["parameters"]["B0_x_nT"];
  ASSERT_EQ(p["baseline_runs"], 20);
  const double center = p["center"], sigma = p["sigma"];
  EXPECT_NEAR(center, kB0_nT[0], 3.0 * sigma);  // the limits are the sensor's own
  ASSERT_LT(3.0 * sigma, 40.0) << "the chart must be able to see a 40 nT jump";
  EXPECT_TRUE(p["violations"].empty()) << p.dump();
  // In control, a calibration of another serial goes ahead.
  EXPECT_EQ(calibrate_other().exit_code, 0);

  check_run(21, 40.0);
  c = chart();
  EXPECT_FALSE(c["in_control"]);
  std::set<std::string> rules;
  for (const auto& v : c["parameters"]["B0_x_nT"]["violations"]) {
    EXPECT_EQ(v["run"], c["latest_run"]);
    rules.insert(v["rule"]);
  }
  EXPECT_TRUE(rules.count("1")) << c.dump();  // beyond 3σ

  const auto refused = calibrate_other();
  EXPECT_EQ(refused.exit_code, 2);
  EXPECT_NE(refused.err.find("check standard CHK-1 is out of control: B0_x_nT breaks rule 1"),
            std::string::npos)
      << refused.err;
  EXPECT_EQ(bench("runs --serial DUT-7 --db bench.db").out.find(" 23 "), std::string::npos);

  const auto accepted =
      calibrate_other("--accept-out-of-control 'customer deadline; checked by hand' --by Ada");
  ASSERT_EQ(accepted.exit_code, 0) << accepted.err;
  const auto show = bench("show 23 --db bench.db");
  EXPECT_NE(show.out.find("out-of-control: accepted by Ada: customer deadline; checked by hand "
                          "(while check standard CHK-1 is out of control: B0_x_nT breaks rule 1"),
            std::string::npos)
      << show.out;
}

TEST_F(CheckStandards, ASlowDriftIsFlaggedBeforeItLeavesTheLimits) {
  // A sensor whose offset repeats to 10 nT at each power-up: a chart σ of several nT.
  for (int i = 1; i <= 20; ++i) check_run(i, 0.0, 10.0);
  const json p = chart()["parameters"]["B0_x_nT"];
  const double center = p["center"], sigma = p["sigma"];
  // A third of σ per run: a few nT.
  const double step_nT = sigma / 3.0;
  EXPECT_GT(step_nT, 1.0);
  for (int k = 1; k <= 20; ++k) {
    check_run(100 + k, k * step_nT, 10.0);
    const json now = chart()["parameters"]["B0_x_nT"];
    if (now["violations"].empty()) continue;
    // The first alarm: a drift rule, on a point still inside the limits.
    RecordProperty("drift_runs_to_alarm", k);
    RecordProperty("drift_step_nT", std::to_string(step_nT));
    RecordProperty("rule", now["violations"].front()["rule"].get<std::string>());
    const double value = now["points"].back()["value"];
    EXPECT_LT(std::abs(value - center), 3.0 * sigma) << now.dump();
    for (const auto& v : now["violations"]) {
      EXPECT_NE(v["rule"], "1") << now.dump();
      EXPECT_NE(v["rule"], "mr") << now.dump();
    }
    // The chart warns; the gate, on rule 1 alone by default, stays open until the lab names
    // the drift's rule among the gate's.
    const std::string rule = now["violations"].front()["rule"];
    EXPECT_EQ(calibrate_other().exit_code, 0);
    const auto refused = calibrate_other("", json::array({"1", rule}));
    EXPECT_EQ(refused.exit_code, 2) << refused.err;
    EXPECT_NE(refused.err.find("check standard CHK-1 is out of control: B0_x_nT breaks"),
              std::string::npos)
        << refused.err;
    return;
  }
  ADD_FAILURE() << "a drift of 20 × σ/3 was never flagged";
}

}  // namespace
}  // namespace hb::e2e
