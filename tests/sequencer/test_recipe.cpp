// Recipe parsing, validation and expansion (docs/recipes.md).
#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "hb/calib/fit.hpp"
#include "hb/instruments/sensor_catalog.hpp"
#include "hb/sequencer/recipe.hpp"

namespace hb::sequencer {
namespace {

using Json = nlohmann::ordered_json;

const std::string kRecipes = std::string(HB_SOURCE_DIR) + "/recipes/";

// A small valid recipe that supports every model; each error test breaks one thing in it.
Json base_recipe() {
  return Json::parse(R"({
    "recipe": "t",
    "format_version": 1,
    "sensor": { "model": "HMR2300R", "rate_hz": 10, "format": "ascii" },
    "limits": { "max_field_nT": 10000 },
    "steps": [
      { "zero_field": { "sessions": 2, "samples": 10 } },
      { "axis_sweep": { "axes": ["x", "y", "z"], "levels_nT": [1000, 2000] } },
      { "validate": { "vectors_nT": [[1000, 1000, 1000]], "limit_per_axis_nT": 50 } }
    ],
    "analysis": { "model": "paper", "compare": ["paper-no-b", "affine"] }
  })");
}

Plan load(const Json& recipe) { return load_recipe_text(recipe.dump(), "r.json"); }

// Loads text that must be refused and returns the error, so each test states path and reason.
RecipeError refusal(const std::string& text) {
  try {
    load_recipe_text(text, "r.json");
  } catch (const RecipeError& e) {
    EXPECT_EQ(e.file(), "r.json");
    return e;
  }
  ADD_FAILURE() << "recipe was accepted";
  return RecipeError("", "", "");
}
RecipeError refusal(const char* text) { return refusal(std::string(text)); }
RecipeError refusal(const Json& recipe) { return refusal(recipe.dump()); }

#define EXPECT_REFUSED(recipe, path, reason_text) \
  do {                                            \
    const RecipeError e_ = refusal(recipe);       \
    EXPECT_EQ(e_.json_path(), path);              \
    EXPECT_EQ(e_.reason(), reason_text);          \
  } while (0)

std::vector<const PlannedStep*> with_role(const Plan& p, StepRole role) {
  std::vector<const PlannedStep*> out;
  for (const auto& s : p.steps) {
    if (s.kind == StepKind::dwell && s.role == role) out.push_back(&s);
  }
  return out;
}

// The sweep under test is steps[1]; the base recipe's sweep moves to the end so the
// analysis stays supported whatever the tested sweep covers.
Json sweep_recipe(const Json& sweep) {
  Json r = base_recipe();
  r["steps"].push_back(r["steps"][1]);
  r["steps"][1]["axis_sweep"] = sweep;
  return r;
}

std::vector<const PlannedStep*> tested_sweep(const Plan& p) {
  std::vector<const PlannedStep*> out;
  for (const auto* s : with_role(p, StepRole::fit)) {
    if (s->source == "steps[1]") out.push_back(s);
  }
  return out;
}

std::vector<double> axis_levels(const Plan& p, std::size_t axis) {
  std::vector<double> out;
  for (const auto* s : tested_sweep(p)) out.push_back(s->field_nT[axis]);
  return out;
}

TEST(Recipe, PaperRecipeExpandsToThePapersProcedure) {
  const Plan p = load_recipe_file(kRecipes + "hmr2300-paper.json");
  EXPECT_EQ(p.recipe_name, "hmr2300-paper");
  EXPECT_EQ(p.sensor.model, "HMR2300R");
  EXPECT_EQ(p.sensor.rate_hz, 10.0);
  EXPECT_EQ(p.sensor.format, instruments::OutputFormat::ascii);
  EXPECT_EQ(p.max_field_nT, 10000.0);
  EXPECT_EQ(p.analysis.model, calib::Model::paper);
  EXPECT_EQ(p.analysis.compare,
            (std::vector<calib::Model>{calib::Model::paper_no_b, calib::Model::affine}));
  ASSERT_EQ(p.steps.size(), 10u + 10u + 30u + 14u);

  // The paper power-cycles the DUT before each 2-minute zero-field session.
  for (std::size_t k = 0; k < 10; ++k) {
    const PlannedStep& cycle = p.steps[2 * k];
    const PlannedStep& zero = p.steps[2 * k + 1];
    EXPECT_EQ(cycle.kind, StepKind::power_cycle);
    EXPECT_EQ(zero.kind, StepKind::dwell);
    EXPECT_EQ(zero.role, StepRole::zero_field);
    EXPECT_EQ(zero.session, static_cast<int>(k));
    EXPECT_EQ(zero.samples, 1200u);
    EXPECT_EQ(zero.field_nT, (Vec3{0, 0, 0}));
    EXPECT_EQ(zero.source, "steps[0]");
  }
  EXPECT_EQ(p.steps[4].label, "power cycle before zero-field session 3/10");
  EXPECT_EQ(p.steps[5].label, "zero field, session 3/10");

  const auto fits = with_role(p, StepRole::fit);
  ASSERT_EQ(fits.size(), 30u);
  for (std::size_t axis = 0; axis < 3; ++axis) {
    for (std::size_t k = 0; k < 10; ++k) {
      Vec3 want{0, 0, 0};
      want[axis] = 500.0 * static_cast<double>(k + 1);
      EXPECT_EQ(fits[10 * axis + k]->field_nT, want);
      EXPECT_EQ(fits[10 * axis + k]->samples, 100u);
    }
  }
  EXPECT_EQ(fits[2]->label, "x = 1500 nT");

  const auto checks = with_role(p, StepRole::validation);
  ASSERT_EQ(checks.size(), 14u);
  EXPECT_EQ(checks[0]->field_nT, (Vec3{1000, 1000, 1000}));
  EXPECT_EQ(checks[13]->field_nT, (Vec3{4000, 4000, 4000}));
  EXPECT_EQ(checks[0]->label, "validate (1000, 1000, 1000) nT");
  for (const auto* s : checks) EXPECT_EQ(s->limit_per_axis_nT, 50.0);

  for (std::size_t i = 0; i < p.steps.size(); ++i) EXPECT_EQ(p.steps[i].index, i);
  EXPECT_EQ(p.total_samples(), 16400u);
}

// A bench that adds nothing to the recipe's own times: coils that follow at once, a sensor
// configured in no time.
InstrumentTiming instant_bench() {
  InstrumentTiming t;
  t.coil_tau_s = 1e-9;
  t.sensor_configure_s = 0.0;
  t.sensor_stop_s = 0.0;
  return t;
}

TEST(Recipe, PaperRecipeLabTimeIsItsOwnTimesPlusWhatTheBenchAdds) {
  const Plan p = load_recipe_file(kRecipes + "hmr2300-paper.json");
  const double zero_field = 10 * (2.0 + 1200 / 10.0);
  const double sweep = 30 * (2.0 + 100 / 10.0);
  const double validate = 14 * (2.0 + 100 / 10.0);
  const double power_cycles = 10 * (1.0 + 2.0);
  EXPECT_DOUBLE_EQ(zero_field + sweep + validate, 1748.0);
  EXPECT_NEAR(p.estimated_lab_time_s(instant_bench()), zero_field + sweep + validate + power_cycles,
              1e-6);
  // The default bench stops and configures the sensor at every power cycle and configures it
  // at the start; 2 s of settling covers the coils' lag of 0.3·ln(ΔB/5 nT) up to a change of
  // 3700 nT, so only the bigger jumps (x 5000 → y 500 and the like) wait longer; the safe
  // end ramps down from the last vector.
  const InstrumentTiming bench;
  const LabTimeEstimate e = estimate_lab_time(p, bench);
  EXPECT_DOUBLE_EQ(e.start_s, bench.sensor_configure_s);
  const double extra = e.total_s() - p.estimated_lab_time_s(instant_bench());
  const double sensor = 10 * (bench.sensor_stop_s + bench.sensor_configure_s) +
                        bench.sensor_configure_s + bench.sensor_stop_s;
  EXPECT_GT(extra, sensor + 0.5);
  EXPECT_LT(extra, sensor + 5.0);
  EXPECT_DOUBLE_EQ(e.total_s(), p.estimated_lab_time_s());
}

TEST(Recipe, ADwellWaitsForTheCoilsWhenItsSettleTimeIsShorterThanTheirLag) {
  Plan p;
  p.sensor.rate_hz = 10.0;
  for (std::size_t i = 0; i < 2; ++i) {
    PlannedStep s;
    s.index = i;
    s.field_nT = {5000.0, 0.0, 0.0};
    s.settle_s = 1.5;
    s.samples = 10;
    s.field_tolerance_nT = 5.0;
    p.steps.push_back(s);
  }
  const LabTimeEstimate e = estimate_lab_time(p);
  // 0 → 5000 nT within 5 nT takes 0.3·ln(1000) = 2.07 s, read again every 0.1 s after 1.5 s.
  EXPECT_NEAR(e.settle_s[0], 2.1, 1e-9);
  EXPECT_NEAR(e.steps_s[0], 2.1 + 10 / 10.0, 1e-9);
  // No change: the settle time as the recipe says.
  EXPECT_NEAR(e.settle_s[1], 1.5, 1e-9);
  // From 5000 nT to within 10 nT of zero: 0.3·ln(500) = 1.86 s on the 0.1 s grid, then the
  // stream stops.
  EXPECT_NEAR(e.end_s, 1.9 + InstrumentTiming{}.sensor_stop_s, 1e-9);
}

TEST(Recipe, QuickRecipeRunsInUnderAMinute) {
  const Plan p = load_recipe_file(kRecipes + "quick.json");
  EXPECT_LT(p.estimated_lab_time_s(), 60.0);
  EXPECT_EQ(with_role(p, StepRole::zero_field).size(), 2u);
  EXPECT_EQ(with_role(p, StepRole::zero_field)[0]->samples, 30u);
  EXPECT_EQ(with_role(p, StepRole::fit).size(), 6u);
  EXPECT_EQ(with_role(p, StepRole::validation).size(), 2u);
  EXPECT_EQ(p.steps[0].kind, StepKind::power_cycle);
  EXPECT_EQ(p.steps[0].off_s, 0.5);
  EXPECT_EQ(p.steps[0].on_s, 1.0);
}

TEST(Recipe, EstimatedTimeCountsWaitsButNotPrompts) {
  Json r = base_recipe();
  r["steps"].push_back({{"wait", {{"seconds", 7.5}}}});
  r["steps"].push_back({{"prompt", {{"message", "Rotate the DUT"}}}});
  r["steps"].push_back({{"power_cycle", Json::object()}});
  const Plan p = load(r);
  // Dwells: 2 zero-field × 10 samples, 6 sweep + 1 validation × 100 samples, 2 s settle each.
  const double dwells = 2 * (2.0 + 1.0) + 7 * (2.0 + 10.0);
  EXPECT_NEAR(p.estimated_lab_time_s(instant_bench()), dwells + 7.5 + (1.0 + 2.0), 1e-6);
  EXPECT_EQ(p.steps.back().kind, StepKind::power_cycle);
  EXPECT_EQ(p.steps[p.steps.size() - 2].message, "Rotate the DUT");
  EXPECT_EQ(p.steps[p.steps.size() - 3].wait_s, 7.5);
}

TEST(Recipe, DwellSettingsComeFromStepThenDefaultsThenBuiltIn) {
  Json r = base_recipe();
  const Plan builtin = load(r);
  EXPECT_EQ(with_role(builtin, StepRole::fit)[0]->settle_s, 2.0);
  EXPECT_EQ(with_role(builtin, StepRole::fit)[0]->samples, 100u);
  EXPECT_EQ(with_role(builtin, StepRole::fit)[0]->field_tolerance_nT, 5.0);

  r["defaults"] = {{"settle_s", 0.5}, {"samples", 40}, {"field_tolerance_nT", 2.0}};
  r["steps"][1]["axis_sweep"]["samples"] = 12;
  const Plan p = load(r);
  const auto* fit = with_role(p, StepRole::fit)[0];
  EXPECT_EQ(fit->settle_s, 0.5);
  EXPECT_EQ(fit->samples, 12u);
  EXPECT_EQ(fit->field_tolerance_nT, 2.0);
  EXPECT_EQ(with_role(p, StepRole::validation)[0]->samples, 40u);
}

TEST(Recipe, ZeroFieldDurationBecomesTheNearestSampleCount) {
  Json r = base_recipe();
  r["steps"][0]["zero_field"] = {{"sessions", 1}, {"duration_s", 2.26}};
  EXPECT_EQ(with_role(load(r), StepRole::zero_field)[0]->samples, 23u);

  r["steps"][0]["zero_field"]["samples"] = 5;
  EXPECT_REFUSED(r, "steps[0].zero_field.duration_s", "give duration_s or samples, not both");
  r["steps"][0]["zero_field"] = {{"sessions", 1}, {"duration_s", 0.01}};
  EXPECT_REFUSED(r, "steps[0].zero_field.duration_s", "0.01 s at 10 Hz gives no samples");
  r["steps"][0]["zero_field"] = {{"sessions", 1}, {"off_s", 0.5}};
  EXPECT_REFUSED(r, "steps[0].zero_field.off_s", "needs \"power_cycle\": true");
}

TEST(Recipe, MalformedJsonNamesLineAndColumn) {
  const RecipeError e = refusal("{\n  \"recipe\": \"t\",\n  x\n}");
  EXPECT_EQ(e.json_path(), "");
  EXPECT_EQ(e.reason().rfind("malformed JSON at line 3, column 3: ", 0), 0u) << e.reason();
  EXPECT_EQ(std::string(e.what()).rfind("r.json: (document): malformed JSON at line 3", 0), 0u);
}

TEST(Recipe, DuplicateKeyIsRefusedWithItsObject) {
  EXPECT_REFUSED(R"({"recipe": "t", "steps": [{"wait": {"seconds": 1}},
                    {"wait": {"seconds": 1, "seconds": 2}}]})",
                 "steps[1].wait", "duplicate key 'seconds'");
}

TEST(Recipe, UnknownKeysAreRefusedAtEveryLevel) {
  Json r = base_recipe();
  r["stpes"] = Json::array();
  EXPECT_REFUSED(r, "", "unknown key 'stpes' (did you mean steps?)");

  r = base_recipe();
  r["steps"][1]["axis_sweep"]["levls_nT"] = Json::array({1});
  EXPECT_REFUSED(r, "steps[1].axis_sweep", "unknown key 'levls_nT' (did you mean levels_nT?)");

  r = base_recipe();
  r["steps"][1]["axis_sweep"]["levels_nT"] = {{"from", 1}, {"to", 2}, {"step", 1}, {"by", 1}};
  EXPECT_REFUSED(r, "steps[1].axis_sweep.levels_nT", "unknown key 'by'");

  r = base_recipe();
  r["sensor"]["baud"] = 9600;
  EXPECT_REFUSED(r, "sensor", "unknown key 'baud'");
}

TEST(Recipe, APromptMayRecordTheAmbientTemperatureAndNothingElse) {
  Json r = base_recipe();
  r["steps"].push_back(
      {{"prompt", {{"message", "Read the thermometer"}, {"record", "ambient_temperature_C"}}}});
  EXPECT_EQ(load(r).steps.back().record, kAmbientTemperature);
  r["steps"].back()["prompt"]["record"] = "humidity";
  EXPECT_REFUSED(r, "steps[3].prompt.record",
                 "unknown quantity 'humidity' (known: ambient_temperature_C)");
}

TEST(Recipe, StepsNeedExactlyOneKnownKind) {
  Json r = base_recipe();
  r["steps"][2] = {{"wait", {{"seconds", 1}}}, {"prompt", {{"message", "m"}}}};
  EXPECT_REFUSED(r, "steps[2]", "must be an object with exactly one key, the step kind");
  r["steps"][2] = {{"sweep", Json::object()}};
  EXPECT_REFUSED(r, "steps[2]",
                 "unknown step kind 'sweep' (known: zero_field, axis_sweep, field, validate, "
                 "power_cycle, prompt, wait, temperature)");
}

TEST(Recipe, WrongTypesAreRefused) {
  Json r = base_recipe();
  r["steps"][1]["axis_sweep"]["settle_s"] = "2";
  EXPECT_REFUSED(r, "steps[1].axis_sweep.settle_s", "must be a number, not a string");
  r = base_recipe();
  r["steps"][0]["zero_field"]["sessions"] = 2.5;
  EXPECT_REFUSED(r, "steps[0].zero_field.sessions", "must be an integer");
  r = base_recipe();
  r["steps"][0]["zero_field"]["power_cycle"] = 1;
  EXPECT_REFUSED(r, "steps[0].zero_field.power_cycle", "must be true or false, not a number");
  r = base_recipe();
  r["steps"][2]["validate"]["vectors_nT"][0] = {1000, 1000};
  EXPECT_REFUSED(r, "steps[2].validate.vectors_nT[0]", "must be an array of 3 numbers [x, y, z]");
  r = base_recipe();
  r["format_version"] = 2;
  EXPECT_REFUSED(r, "format_version", "must be 1 (the only format this program reads)");
  r = base_recipe();
  r.erase("sensor");
  EXPECT_REFUSED(r, "sensor", "is required");
}

TEST(Recipe, EmptyListsAndNonPositiveValuesAreRefused) {
  Json r = base_recipe();
  r["steps"][1]["axis_sweep"]["axes"] = Json::array();
  EXPECT_REFUSED(r, "steps[1].axis_sweep.axes", "must not be empty");
  r = base_recipe();
  r["steps"] = Json::array();
  EXPECT_REFUSED(r, "steps", "must not be empty");
  r = base_recipe();
  r["steps"][0]["zero_field"]["sessions"] = 0;
  EXPECT_REFUSED(r, "steps[0].zero_field.sessions", "must be >= 1");
  r = base_recipe();
  r["steps"][1]["axis_sweep"]["levels_nT"] = {{"from", 500}, {"to", 5000}, {"step", 0}};
  EXPECT_REFUSED(r, "steps[1].axis_sweep.levels_nT.step", "must be > 0");
  r = base_recipe();
  r["steps"][2]["validate"]["limit_per_axis_nT"] = -50;
  EXPECT_REFUSED(r, "steps[2].validate.limit_per_axis_nT", "must be > 0");
  r = base_recipe();
  r["steps"][1]["axis_sweep"]["axes"] = {"x", "x"};
  EXPECT_REFUSED(r, "steps[1].axis_sweep.axes[1]", "repeats axis 'x'");
}

TEST(Recipe, FieldsBeyondTheLimitNameTheElement) {
  Json r = base_recipe();
  r["steps"][2]["validate"]["vectors_nT"] = {{1, 2, 3}, {4, 5, 6}, {7, 8, 9}, {0, -12000, 0}};
  EXPECT_REFUSED(r, "steps[2].validate.vectors_nT[3][1]",
                 "-12000 nT beyond limits.max_field_nT (10000)");
  r = base_recipe();
  r["steps"][1]["axis_sweep"]["levels_nT"] = {1000, 12000};
  EXPECT_REFUSED(r, "steps[1].axis_sweep.levels_nT[1]",
                 "level 12000 nT beyond limits.max_field_nT (10000)");
  r = base_recipe();
  r["steps"][1]["axis_sweep"]["levels_nT"] = {{"from", 500}, {"to", 12000}, {"step", 500}};
  EXPECT_REFUSED(r, "steps[1].axis_sweep.levels_nT.to",
                 "level 12000 nT beyond limits.max_field_nT (10000)");
  // Without `limits`, the controller's default 100 000 nT applies.
  r = base_recipe();
  r.erase("limits");
  r["steps"][1]["axis_sweep"]["levels_nT"] = {1000, 12000};
  EXPECT_EQ(load(r).max_field_nT, 100000.0);
  r["steps"][1]["axis_sweep"]["levels_nT"] = {1000, 100001};
  EXPECT_REFUSED(r, "steps[1].axis_sweep.levels_nT[1]",
                 "level 100001 nT beyond limits.max_field_nT (100000)");
}

TEST(Recipe, SensorRateAndFormatAreChecked) {
  Json r = base_recipe();
  r["sensor"]["rate_hz"] = 15;
  EXPECT_REFUSED(r, "sensor.rate_hz",
                 "rate 15 Hz not offered by HMR2300R (offers 10, 20, 25, 30, 40, 50, 60, 100, "
                 "123, 154)");
  r["sensor"]["rate_hz"] = 60;
  EXPECT_REFUSED(r, "sensor.rate_hz",
                 "rate 60 Hz in ascii is more than the serial link carries at 19200 baud (ascii "
                 "up to 50 Hz)");
  r["sensor"]["format"] = "binary";
  r["sensor"]["rate_hz"] = 154;
  EXPECT_EQ(load(r).sensor.format, instruments::OutputFormat::binary);
  r["sensor"]["format"] = "hex";
  EXPECT_REFUSED(r, "sensor.format", "must be 'ascii' or 'binary', not 'hex'");
  r = base_recipe();
  r["sensor"]["model"] = "HMC5883";
  EXPECT_REFUSED(r, "sensor.model", "unknown sensor model 'HMC5883' (known: HMR2300, HMR2300R)");
  EXPECT_EQ(instruments::find_sensor_model("HMC5883"), nullptr);
  ASSERT_NE(instruments::find_sensor_model("HMR2300"), nullptr);
  EXPECT_EQ(instruments::find_sensor_model("HMR2300")->rates_sps.size(), 10u);
}

TEST(Recipe, ModelsTheStepsCannotSupportAreRefused) {
  Json r = base_recipe();
  r["steps"].erase(0);
  EXPECT_REFUSED(r, "analysis.model", "model 'paper' needs a zero-field step");

  r = base_recipe();
  r["steps"][1]["axis_sweep"]["axes"] = {"x", "y"};
  r["steps"].push_back({{"field", {{"field_nT", {0, 0, 3000}}}}});
  r["steps"].push_back({{"field", {{"field_nT", {0, 0, 3000}}, {"role", "fit"}}}});
  // A check dwell or a multi-axis field is no second level on z.
  r["steps"].push_back({{"field", {{"field_nT", {0, 0, 4000}}, {"role", "check"}}}});
  r["steps"].push_back({{"field", {{"field_nT", {10, 0, 4000}}}}});
  EXPECT_REFUSED(r, "analysis.model",
                 "model 'paper' needs at least 2 distinct non-zero single-axis levels on axis z "
                 "(found 1)");
  r["analysis"] = {{"model", "affine"}, {"compare", {"paper-no-b"}}};
  EXPECT_REFUSED(r, "analysis.compare[0]",
                 "model 'paper-no-b' needs at least 2 distinct non-zero single-axis levels on "
                 "axis z (found 1)");
  r["analysis"] = {{"model", "affine"}};
  EXPECT_EQ(load(r).analysis.model, calib::Model::affine);

  r = base_recipe();
  r["analysis"]["model"] = "polynomial";
  EXPECT_REFUSED(r, "analysis.model",
                 "unknown model 'polynomial' (known: paper, paper-no-b, affine)");
  r = base_recipe();
  r["analysis"]["compare"] = {"affine", "affine"};
  EXPECT_REFUSED(r, "analysis.compare[1]", "repeats model 'affine'");
}

TEST(Recipe, AffineNeedsAFullRankDesign) {
  // Four fields in the x-y plane: the design [1, Bx, By, Bz] has rank 3.
  Json r = base_recipe();
  r["steps"] = {{{"field", {{"field_nT", {1000, 0, 0}}}}},
                {{"field", {{"field_nT", {0, 1000, 0}}}}},
                {{"field", {{"field_nT", {2000, 0, 0}}}}},
                {{"field", {{"field_nT", {0, 2000, 0}}}}}};
  r["analysis"] = {{"model", "affine"}};
  EXPECT_REFUSED(r, "analysis.model",
                 "model 'affine' needs non-zero fit fields whose design [1, Bx, By, Bz] has rank "
                 "4 (found rank 3)");
  r["steps"].push_back({{"field", {{"field_nT", {0, 0, 1000}}}}});
  EXPECT_NO_THROW(load(r));
}

TEST(Recipe, LevelRangeIncludesItsEndOnlyWhenOnTheGrid) {
  EXPECT_EQ(
      axis_levels(load(sweep_recipe({{"axes", {"x"}},
                                     {"levels_nT", {{"from", 0.1}, {"to", 0.3}, {"step", 0.1}}}})),
                  0),
      (std::vector<double>{0.1, 0.1 + 0.1, 0.3}));
  EXPECT_EQ(
      axis_levels(load(sweep_recipe({{"axes", {"y"}},
                                     {"levels_nT", {{"from", 500}, {"to", 1800}, {"step", 500}}}})),
                  1),
      (std::vector<double>{500, 1000, 1500}));
  EXPECT_EQ(
      axis_levels(load(sweep_recipe(
                      {{"axes", {"z"}}, {"levels_nT", {{"from", 700}, {"to", 700}, {"step", 1}}}})),
                  2),
      (std::vector<double>{700}));
  EXPECT_REFUSED(
      sweep_recipe({{"axes", {"x"}}, {"levels_nT", {{"from", 500}, {"to", 100}, {"step", 100}}}}),
      "steps[1].axis_sweep.levels_nT.to", "must be >= from (500)");
}

TEST(Recipe, PolarityBothAndUpDownOrder) {
  const Plan both =
      load(sweep_recipe({{"axes", {"x", "z"}}, {"levels_nT", {2000, 1000}}, {"polarity", "both"}}));
  EXPECT_EQ(axis_levels(both, 0), (std::vector<double>{1000, -1000, 2000, -2000, 0, 0, 0, 0}));
  EXPECT_EQ(axis_levels(both, 2), (std::vector<double>{0, 0, 0, 0, 1000, -1000, 2000, -2000}));

  const Plan up_down = load(
      sweep_recipe({{"axes", {"y"}}, {"levels_nT", {1000, 3000, 2000}}, {"order", "up-down"}}));
  EXPECT_EQ(axis_levels(up_down, 1), (std::vector<double>{1000, 2000, 3000, 2000, 1000}));
  const auto fits = tested_sweep(up_down);
  EXPECT_EQ(fits[1]->label, "y = 2000 nT");
  EXPECT_EQ(fits[3]->label, "y = 2000 nT (down)");

  const Plan both_up_down = load(sweep_recipe(
      {{"axes", {"x"}}, {"levels_nT", {1000, 2000}}, {"polarity", "both"}, {"order", "up-down"}}));
  EXPECT_EQ(axis_levels(both_up_down, 0),
            (std::vector<double>{1000, -1000, 2000, -2000, 1000, -1000}));

  EXPECT_REFUSED(
      sweep_recipe({{"axes", {"x"}}, {"levels_nT", {1000, -1000}}, {"polarity", "both"}}),
      "steps[1].axis_sweep.levels_nT[1]", "must be > 0 with polarity 'both'");
  EXPECT_REFUSED(sweep_recipe({{"axes", {"x"}}, {"levels_nT", {1000}}, {"order", "random"}}),
                 "steps[1].axis_sweep.order", "must be 'ascending' or 'up-down', not 'random'");
}

TEST(Recipe, MissingFileIsARecipeError) {
  const std::string path = kRecipes + "no-such-recipe.json";
  try {
    load_recipe_file(path);
    FAIL() << "missing file was accepted";
  } catch (const RecipeError& e) {
    EXPECT_EQ(e.file(), path);
    EXPECT_EQ(e.json_path(), "");
    EXPECT_EQ(e.reason(), "cannot open: No such file or directory");
  }
}

TEST(Recipe, ReadTextFileReturnsTheExactBytes) {
  const auto path = std::filesystem::temp_directory_path() / "hb_test_recipe_bytes.json";
  const std::string text = "{ \"a\": 1 }\r\n\n";
  {
    std::ofstream out(path, std::ios::binary);
    out << text;
  }
  EXPECT_EQ(read_text_file(path.string()), text);
  std::filesystem::remove(path);
}

TEST(Plan, KindAndRoleNamesRoundTrip) {
  for (StepKind k : {StepKind::dwell, StepKind::power_cycle, StepKind::prompt, StepKind::wait}) {
    EXPECT_EQ(step_kind_from_string(to_string(k)), k);
  }
  for (StepRole r : {StepRole::none, StepRole::zero_field, StepRole::fit, StepRole::check,
                     StepRole::validation}) {
    EXPECT_EQ(step_role_from_string(to_string(r)), r);
  }
  EXPECT_STREQ(to_string(StepRole::zero_field), "zero_field");
  EXPECT_FALSE(step_kind_from_string("sweep").has_value());
  EXPECT_FALSE(step_role_from_string("").has_value());
}

TEST(Recipe, TheDecisionRuleIsGuardedUnlessAValidateStepNamesAnother) {
  Json r = base_recipe();
  EXPECT_EQ(load(r).analysis.decision_rule, calib::DecisionRule::guarded);
  r["steps"][2]["validate"]["decision_rule"] = "non-binary";
  EXPECT_EQ(load(r).analysis.decision_rule, calib::DecisionRule::non_binary);
  r["steps"][2]["validate"]["decision_rule"] = "simple";
  EXPECT_EQ(load(r).analysis.decision_rule, calib::DecisionRule::simple);
  r["steps"][2]["validate"]["decision_rule"] = "ILAC";
  EXPECT_REFUSED(r.dump(), "steps[2].validate.decision_rule",
                 "must be 'guarded', 'simple' or 'non-binary', not 'ILAC'");
}

TEST(Recipe, EveryValidateStepJudgesUnderOneRule) {
  Json r = base_recipe();
  r["steps"][2]["validate"]["decision_rule"] = "simple";
  r["steps"].push_back(r["steps"][2]);
  EXPECT_EQ(load(r).analysis.decision_rule, calib::DecisionRule::simple);
  r["steps"][3]["validate"].erase("decision_rule");  // silent: the rule stays
  EXPECT_EQ(load(r).analysis.decision_rule, calib::DecisionRule::simple);
  r["steps"][3]["validate"]["decision_rule"] = "guarded";
  EXPECT_REFUSED(r.dump(), "steps[3].validate.decision_rule",
                 "'guarded' differs from the rule 'simple' of steps[2].validate.decision_rule: "
                 "a run's validation is judged under one decision rule");
}

}  // namespace
}  // namespace hb::sequencer

namespace hb::sequencer {
namespace {

TEST(RecipeSessions, TwoZeroFieldBlocksAreDifferentPowerSessions) {
  // Zero field before and after the sweep (a drift check): four power sessions, numbered
  // across the plan, so the B0 fit never pools two different power-ups as one session.
  const auto plan = load_recipe_text(R"({
    "recipe": "drift", "format_version": 1,
    "sensor": {"model": "HMR2300R", "rate_hz": 10, "format": "ascii"},
    "steps": [
      {"zero_field": {"sessions": 2, "power_cycle": true, "samples": 10}},
      {"axis_sweep": {"axes": ["x", "y", "z"], "levels_nT": [1000, 2000]}},
      {"zero_field": {"sessions": 2, "power_cycle": true, "samples": 10}}
    ]})",
                                     "drift.json");
  std::vector<int> sessions;
  for (const auto& s : plan.steps)
    if (s.role == StepRole::zero_field) sessions.push_back(s.session);
  EXPECT_EQ(sessions, (std::vector<int>{0, 1, 2, 3}));
}

// A line of two levels keeps no residual degree of freedom, so its σ can only come from the
// dwells' sems, which the fits trust from kMinSamplesForWeights samples up: a design with
// fewer is refused before anything runs, naming the step, whatever the model's name.
TEST(Recipe, ADesignWhoseUncertaintiesCannotBeFiniteIsRefusedNamingTheStep) {
  Json r = base_recipe();
  r["steps"][1]["axis_sweep"]["samples"] = 3;
  const RecipeError e = refusal(r.dump());
  EXPECT_EQ(e.json_path(), "analysis.model");
  EXPECT_EQ(e.reason(),
            "model 'paper': the line of axis x (steps[1]) has 2 levels and dwells of 3 samples: "
            "no degree of freedom is left for its uncertainty (give it more levels, or 10 or more "
            "samples per dwell)");
  // Three levels leave one degree of freedom: the residuals give σ.
  r["steps"][1]["axis_sweep"]["levels_nT"] = {1000, 2000, 3000};
  EXPECT_NO_THROW(load(r));
  r["steps"][1]["axis_sweep"]["levels_nT"] = {1000, 2000};
  r["steps"][1]["axis_sweep"]["samples"] = static_cast<int>(calib::kMinSamplesForWeights);
  EXPECT_NO_THROW(load(r));
}

TEST(Recipe, EveryStepKnowsItsPowerSession) {
  const Plan p = load_recipe_file(std::string(HB_SOURCE_DIR) + "/recipes/quick.json");
  // quick.json: power cycle, zero field, power cycle, zero field, sweep, validation.
  std::vector<int> sessions;
  for (const auto& s : p.steps) sessions.push_back(s.power_session);
  EXPECT_EQ(sessions, (std::vector<int>{1, 1, 2, 2, 2, 2, 2, 2, 2, 2, 2, 2}));
  Json r = base_recipe();  // no power cycle: all in the run's first power-up
  for (const auto& s : load(r).steps) EXPECT_EQ(s.power_session, 0);
}

TEST(Recipe, TheEstimatorIsSessionReferencedUnlessTheRecipeAsksForThePapers) {
  Json r = base_recipe();
  EXPECT_EQ(load(r).analysis.estimator, calib::Estimator::session_referenced);
  r["analysis"]["estimator"] = "paper";
  EXPECT_EQ(load(r).analysis.estimator, calib::Estimator::paper);
  r["analysis"]["estimator"] = "referenced";
  EXPECT_REFUSED(r.dump(), "analysis.estimator",
                 "must be 'session-referenced' or 'paper', not 'referenced'");
}

}  // namespace
}  // namespace hb::sequencer
