// A recipe document: its identity, sensor, defaults, limits, steps and analysis, refused
// with the file, the JSON path and the reason before any instrument moves (docs/recipes.md).
#include "hb/sequencer/recipe.hpp"

#include <algorithm>
#include <cmath>
#include <iomanip>
#include <sstream>

#include "hb/calib/design.hpp"
#include "hb/instruments/sensor_catalog.hpp"
#include "recipe_parser.hpp"

namespace hb::sequencer {

namespace detail {

namespace {

// Without `limits`, the simulator's and the controller's default field limit (HR 13-14).
constexpr double kDefaultMaxField_nT = 100000.0;

}  // namespace

std::string format_number(double v) {
  if (std::isfinite(v) && std::floor(v) == v && std::fabs(v) < 1e15) {
    return std::to_string(static_cast<long long>(v));
  }
  std::ostringstream os;
  os << std::setprecision(10) << v;
  return os.str();
}

std::string format_vector(const Vec3& v) {
  return "(" + format_number(v[0]) + ", " + format_number(v[1]) + ", " + format_number(v[2]) + ")";
}

Plan RecipeParser::parse(const JsonReader& doc) {
  if (!doc.is_object()) doc.object({});
  // First, so that a future format is refused as such, not as a list of unknown keys.
  const JsonReader version = doc.at("format_version");
  if (!version.json().is_number() || version.json().get<double>() != 1.0)
    version.fail("must be 1 (the only format this program reads)");
  // "$schema" lets an editor find the recipe schema for completion; it means nothing here.
  doc.object({"$schema", "recipe", "format_version", "description", "purpose", "sensor", "defaults",
              "limits", "steps", "analysis"});
  if (const auto s = doc.get("$schema")) s->string();
  plan_.recipe_name = doc.at("recipe").string(true);
  if (const auto d = doc.get("description")) plan_.description = d->string();
  if (const auto p = doc.get("purpose")) plan_.purpose = p->choice({"calibration", "check"});
  parse_sensor(doc.at("sensor"));
  if (const auto d = doc.get("defaults")) {
    d->object({"settle_s", "samples", "field_tolerance_nT"});
    defaults_ = read_dwell(*d, defaults_);
  }
  plan_.max_field_nT = kDefaultMaxField_nT;
  if (const auto l = doc.get("limits")) {
    l->object({"max_field_nT"});
    plan_.max_field_nT = l->at("max_field_nT").number(Bound::positive);
  }
  const JsonReader steps = doc.at("steps");
  const std::size_t n = steps.array();
  std::size_t cycles = 0, counted = 0;
  for (std::size_t i = 0; i < n; ++i) {
    parse_step(steps[i]);
    if (plan_.steps.size() > kMaxPlanSteps)
      steps[i].fail("makes the plan longer than " + std::to_string(kMaxPlanSteps) +
                    " steps, the most a recipe may have");
    for (; counted < plan_.steps.size(); ++counted)
      if (plan_.steps[counted].kind == StepKind::power_cycle) ++cycles;
    if (cycles > kMaxPowerCycles)
      steps[i].fail("makes the plan power-cycle the sensor more than " +
                    std::to_string(kMaxPowerCycles) + " times, the most a recipe may");
  }
  int power_session = 0;
  for (std::size_t i = 0; i < plan_.steps.size(); ++i) {
    plan_.steps[i].index = i;
    if (plan_.steps[i].kind == StepKind::power_cycle) ++power_session;
    plan_.steps[i].power_session = power_session;
  }
  parse_analysis(doc.get("analysis"));
  return std::move(plan_);
}

void RecipeParser::parse_sensor(const JsonReader& s) {
  s.object({"model", "rate_hz", "format"});
  const JsonReader model = s.at("model");
  plan_.sensor.model = model.string(true);
  const auto* facts = instruments::find_sensor_model(plan_.sensor.model);
  if (facts == nullptr)
    model.fail("unknown sensor model '" + plan_.sensor.model +
               "' (known: " + instruments::known_sensor_models() + ")");
  const JsonReader rate_j = s.at("rate_hz");
  const double rate = rate_j.number(Bound::positive);
  if (!facts->offers_rate(rate))
    rate_j.fail("rate " + format_number(rate) + " Hz not offered by " + plan_.sensor.model +
                " (offers " + facts->rates_text() + ")");
  plan_.sensor.rate_hz = rate;
  const std::string format = s.at("format").choice({"ascii", "binary"});
  plan_.sensor.format =
      format == "ascii" ? instruments::OutputFormat::ascii : instruments::OutputFormat::binary;
  // The baud rate lives in the instrument URI, not the recipe, so a recipe can only be held
  // to the fastest link the sensor has.
  const int max_rate = facts->max_rate_sps(plan_.sensor.format);
  if (rate > max_rate)
    rate_j.fail("rate " + format_number(rate) + " Hz in " + format +
                " is more than the serial link carries at " + std::to_string(facts->bauds.back()) +
                " baud (" + format + " up to " + format_number(max_rate) + " Hz)");
}

void RecipeParser::parse_analysis(const std::optional<JsonReader>& a) {
  // A model the calibration library does not know is refused by model_shortfall, with the
  // list of those it knows.
  auto model_of = [this](const JsonReader& j, const std::string& path) {
    const std::string name = j.string();
    if (const auto why = model_shortfall(name)) throw common::JsonError(file_, path, *why);
    return *calib::model_from_string(name);
  };
  if (a) {
    a->object({"model", "compare", "estimator"});
    if (const auto m = a->get("model")) plan_.analysis.model = model_of(*m, "analysis.model");
    if (const auto e = a->get("estimator")) {
      std::vector<std::string> names;
      for (const auto estimator : calib::all_estimators())
        names.emplace_back(calib::to_string(estimator));
      plan_.analysis.estimator = *calib::estimator_from_string(e->choice(names));
    }
  }
  // The default model too must be one the steps support.
  if (const auto why = model_shortfall(calib::to_string(plan_.analysis.model)))
    throw common::JsonError(file_, "analysis.model", *why);
  const auto compare = a ? a->get("compare") : std::nullopt;
  if (!compare) return;
  // An empty list is allowed: it says "compare nothing", as its absence does.
  const std::size_t n = compare->array(false);
  for (std::size_t i = 0; i < n; ++i) {
    const JsonReader item = (*compare)[i];
    const std::string name = item.string();
    const auto& seen = plan_.analysis.compare;
    const auto model = calib::model_from_string(name);
    if (model && (*model == plan_.analysis.model ||
                  std::find(seen.begin(), seen.end(), *model) != seen.end()))
      item.fail("repeats model '" + name + "'");
    plan_.analysis.compare.push_back(model_of(item, item.path()));
  }
}

// A model the plan's dwells cannot determine is refused before anything runs; the fits ask
// the same question of the recorded steps.
std::optional<std::string> RecipeParser::model_shortfall(const std::string& model) const {
  const auto m = calib::model_from_string(model);
  if (!m) return "unknown model '" + model + "' (known: " + calib::known_models() + ")";
  std::vector<calib::DesignPoint> points;
  for (const PlannedStep& s : plan_.steps) {
    if (s.kind != StepKind::dwell) continue;
    if (const auto role = calib_role(s.role))
      points.push_back({*role, calib::to_vec3(s.field_nT), s.samples, s.source});
  }
  if (const auto why = calib::design_shortfall(*m, points)) return "model '" + model + "' " + *why;
  if (const auto why = calib::uncertainty_shortfall(*m, points))
    return "model '" + model + "': " + *why;
  return std::nullopt;
}

}  // namespace detail

Plan load_recipe_text(const std::string& text, const std::string& file) {
  const common::Json doc = common::parse_json(text, file);
  return detail::RecipeParser(file).parse(detail::JsonReader(doc, file));
}

Plan load_recipe_file(const std::string& path) {
  return load_recipe_text(common::read_text_file(path), path);
}

std::string read_text_file(const std::string& path) { return common::read_text_file(path); }

}  // namespace hb::sequencer
