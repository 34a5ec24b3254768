// Broken recipes are refused by `bench check` and `bench run` with exit 2 and an error naming
// the file and the JSON path; nothing is stored (docs/recipes.md).
#include <nlohmann/json.hpp>

#include "e2e_support.hpp"

namespace hb::e2e {
namespace {

using nlohmann::json;

struct Broken {
  const char* name;
  const char* expected_path;  // in the error message, after the file name
  std::function<void(json&)> edit;
  const char* raw = nullptr;  // replaces the whole text when set
};

class RecipeErrors : public BenchTest {};

TEST_F(RecipeErrors, EveryKindOfBrokenRecipeIsRefusedWithFileAndPath) {
  const json base = json::parse(slurp(repo("recipes/quick.json")));
  const std::vector<Broken> cases = {
      {"malformed", "(document)", nullptr, "{\"recipe\": \"x\",\n  \"steps\": [\n"},
      {"unknown-key", "(document)", [](json& j) { j["stpes"] = 1; }},
      {"unknown-step-key", "steps[1].axis_sweep",
       [](json& j) { j["steps"][1]["axis_sweep"]["levls_nT"] = 1; }},
      {"wrong-type", "sensor.rate_hz", [](json& j) { j["sensor"]["rate_hz"] = "ten"; }},
      {"bad-count", "steps[0].zero_field.sessions",
       [](json& j) { j["steps"][0]["zero_field"]["sessions"] = 0; }},
      {"beyond-limit", "steps[2].validate.vectors_nT[1][0]",
       [](json& j) { j["steps"][2]["validate"]["vectors_nT"][1][0] = 1e6; }},
      {"unsupported-rate", "sensor.rate_hz", [](json& j) { j["sensor"]["rate_hz"] = 15; }},
      {"unsupported-model", "analysis.model",
       [](json& j) { j["steps"].erase(0); }},  // paper without a zero-field step
      {"empty-steps", "steps", [](json& j) { j["steps"] = json::array(); }},
  };
  for (const auto& c : cases) {
    SCOPED_TRACE(c.name);
    std::string text;
    if (c.raw) {
      text = c.raw;
    } else {
      json j = base;
      c.edit(j);
      text = j.dump(2);
    }
    const std::string file = std::string(c.name) + ".json";
    spit(dir_ / file, text);
    const std::string where = file + ": " + c.expected_path + ":";
    const auto check = bench("check " + file);
    EXPECT_EQ(check.exit_code, 2) << check.out;
    EXPECT_NE(check.err.find(where), std::string::npos) << check.err;
    const auto run = bench("run " + file + " --db bench.db --quiet");
    EXPECT_EQ(run.exit_code, 2);
    EXPECT_NE(run.err.find(where), std::string::npos) << run.err;
    EXPECT_FALSE(std::filesystem::exists(dir_ / "bench.db")) << "a refused recipe stored something";
  }
}

// A misspelt key is named with the key that was probably meant; a key like no other is not.
TEST_F(RecipeErrors, AMisspeltKeyGetsTheNearestKnownOne) {
  json j = json::parse(slurp(repo("recipes/quick.json")));
  auto& validate = j["steps"][2]["validate"];
  validate["limit_per_axis_n"] = validate["limit_per_axis_nT"];
  validate.erase("limit_per_axis_nT");
  spit(dir_ / "typo.json", j.dump(2));
  for (const char* command : {"check typo.json", "run typo.json --db bench.db --quiet"}) {
    const auto r = bench(command);
    EXPECT_EQ(r.exit_code, 2) << command;
    EXPECT_EQ(r.err,
              "bench: typo.json: steps[2].validate: unknown key 'limit_per_axis_n' (did you mean "
              "limit_per_axis_nT?)\n")
        << command;
  }
  j = json::parse(slurp(repo("recipes/quick.json")));
  j["colour"] = "blue";
  spit(dir_ / "far.json", j.dump(2));
  const auto far = bench("check far.json");
  EXPECT_EQ(far.exit_code, 2);
  EXPECT_NE(far.err.find("far.json: (document): unknown key 'colour'"), std::string::npos)
      << far.err;
  EXPECT_EQ(far.err.find("did you mean"), std::string::npos) << far.err;
}

TEST_F(RecipeErrors, CheckPrintsThePlanWithoutTouchingAnything) {
  const auto r = bench("check " + quote(repo("recipes/hmr2300-paper.json")));
  ASSERT_EQ(r.exit_code, 0) << r.err;
  EXPECT_NE(r.out.find("16400 samples"), std::string::npos) << r.out;
  EXPECT_NE(r.out.find("zero field, session 10/10"), std::string::npos) << r.out;
  // 1748 s dwells + 10 × 3 s cycles, + 5 s the bench adds: the coils' settling after the
  // bigger jumps (x 5000 → y 500 nT and the like) and the safe end's ramp down.
  EXPECT_NE(r.out.find("1783 s"), std::string::npos) << r.out;
  EXPECT_FALSE(std::filesystem::exists(dir_ / "bench.db"));
}

TEST_F(RecipeErrors, CheckRefusesACalibrationWhoseSettlingWouldBiasItsFit) {
  // Dwells of 12 samples after a short settle and a loose readback tolerance, on a bench whose
  // coils lag with τ = 0.3 s and a sensor without noise: the lag's tail in a dwell's mean is
  // several nT, above the q/√12 that rounding leaves there.
  const std::string recipe = R"({ "recipe": "short", "format_version": 1, "description": "",
    "sensor": { "model": "HMR2300R", "rate_hz": 10, "format": "ascii" },
    "defaults": { "settle_s": SETTLE, "samples": 12, "field_tolerance_nT": 50 },
    "limits": { "max_field_nT": 10000 },
    "steps": [
      { "zero_field": { "sessions": 2, "power_cycle": true, "duration_s": 3 } },
      { "axis_sweep": { "axes": ["x", "y", "z"], "levels_nT": [2000, 5000] } } ],
    "analysis": { "model": "paper" } })";
  auto with_settle = [&](const std::string& settle) {
    std::string text = recipe;
    text.replace(text.find("SETTLE"), 6, settle);
    return text;
  };
  spit(dir_ / "quiet.json",
       R"({"coil": "sim", "magnetometer": "sim",
           "sim": {"sensor": {"noise_nT": 0, "session_sigma_nT": 0}}})");
  spit(dir_ / "short.json", with_settle("0.5"));
  const auto refused = bench("check short.json --config quiet.json");
  EXPECT_EQ(refused.exit_code, 2) << refused.out;
  EXPECT_NE(refused.err.find("short.json: steps[1] (x = 2000 nT): the coils' lag (τ = 0.3 s)"),
            std::string::npos)
      << refused.err;
  EXPECT_NE(refused.err.find("give it a settle_s of at least"), std::string::npos) << refused.err;
  // With the settle it asks for, and a little more for the later steps, it is accepted.
  spit(dir_ / "short.json", with_settle("2.5"));
  const auto accepted = bench("check short.json --config quiet.json");
  EXPECT_EQ(accepted.exit_code, 0) << accepted.err;
  // A check run certifies nothing: told, not refused.
  std::string check = with_settle("0.5");
  check.replace(check.find("\"description\""), 0, "\"purpose\": \"check\", ");
  spit(dir_ / "short.json", check);
  const auto told = bench("check short.json --config quiet.json");
  EXPECT_EQ(told.exit_code, 0) << told.err;
  EXPECT_NE(told.err.find("bench: warning: steps[1]"), std::string::npos) << told.err;
}

TEST_F(RecipeErrors, UsageErrorsExitTwo) {
  EXPECT_EQ(bench("").exit_code, 2);
  EXPECT_EQ(bench("run").exit_code, 2);
  EXPECT_EQ(bench("frobnicate").exit_code, 2);
  EXPECT_EQ(bench("report --db nothing-here.db --serial X").exit_code, 2);
  spit(dir_ / "bad-config.json",
       R"({"coil": "sim", "sim": {"sensor": {"A": [[1, 0, 0], [0, "one", 0], [0, 0, 1]]}}})");
  const auto r =
      bench("run " + quote(repo("recipes/quick.json")) + " --config bad-config.json --db bench.db");
  EXPECT_EQ(r.exit_code, 2);
  EXPECT_NE(r.err.find("bad-config.json: sim.sensor.A[1][1]"), std::string::npos) << r.err;
  // A number beyond double range is malformed JSON too (found by fuzz_config).
  spit(dir_ / "huge.json", R"({"sim": {"seed": 1e400}})");
  const auto huge =
      bench("run " + quote(repo("recipes/quick.json")) + " --config huge.json --db bench.db");
  EXPECT_EQ(huge.exit_code, 2);
  EXPECT_NE(huge.err.find("huge.json: (document): malformed JSON"), std::string::npos) << huge.err;
  const auto nodb =
      bench("run " + quote(repo("recipes/quick.json")) + " --db no/such/folder/bench.db");
  EXPECT_EQ(nodb.exit_code, 2);
  EXPECT_NE(nodb.err.find("no/such/folder/bench.db"), std::string::npos) << nodb.err;
  EXPECT_EQ(bench("run --help").exit_code, 0);
}

}  // namespace
}  // namespace hb::e2e
