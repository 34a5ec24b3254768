// The step kinds of a recipe and how each expands into the plan's atomic steps.
#include <algorithm>
#include <cmath>

#include "hb/instruments/sensor_catalog.hpp"
#include "recipe_parser.hpp"

namespace hb::sequencer::detail {

namespace {

// DUT power cycle: 1 s off lets the supply discharge; 2 s on covers the HMR2300's start-up.
constexpr double kDefaultOff_s = 1.0;
constexpr double kDefaultOn_s = 2.0;
constexpr const char* kAxisNames[] = {"x", "y", "z"};

}  // namespace

double RecipeParser::within_limit(double v, const JsonReader& where, const char* what) const {
  if (std::fabs(v) > plan_.max_field_nT)
    where.fail(what + format_number(v) + " nT beyond limits.max_field_nT (" +
               format_number(plan_.max_field_nT) + ")");
  return v;
}

Vec3 RecipeParser::field_vector(const JsonReader& j) const {
  const Vec3 v = j.vec3();
  for (std::size_t i = 0; i < 3; ++i) within_limit(v[i], j[i], "");
  return v;
}

// The dwell overrides every dwell-producing step (and `defaults`) accepts.
DwellSettings RecipeParser::read_dwell(const JsonReader& obj, DwellSettings base) const {
  if (const auto j = obj.get("settle_s")) base.settle_s = j->number(Bound::non_negative);
  if (const auto j = obj.get("samples")) base.samples = j->count(kMaxSamples);
  if (const auto j = obj.get("field_tolerance_nT"))
    base.field_tolerance_nT = j->number(Bound::positive);
  return base;
}

void RecipeParser::add_dwell(StepRole role, const Vec3& field, const DwellSettings& d,
                             std::string label, const std::string& source, int session,
                             double limit_per_axis_nT) {
  PlannedStep s;
  s.kind = StepKind::dwell;
  s.role = role;
  s.label = std::move(label);
  s.source = source;
  s.field_nT = field;
  s.settle_s = d.settle_s;
  s.samples = d.samples;
  s.field_tolerance_nT = d.field_tolerance_nT;
  s.session = session;
  s.limit_per_axis_nT = limit_per_axis_nT;
  plan_.steps.push_back(std::move(s));
}

void RecipeParser::add_power_cycle(double off_s, double on_s, std::string label,
                                   const std::string& source) {
  PlannedStep s;
  s.kind = StepKind::power_cycle;
  s.label = std::move(label);
  s.source = source;
  s.off_s = off_s;
  s.on_s = on_s;
  plan_.steps.push_back(std::move(s));
}

std::pair<double, double> RecipeParser::power_cycle_times(const JsonReader& body) const {
  double off_s = kDefaultOff_s;
  double on_s = kDefaultOn_s;
  if (const auto j = body.get("off_s")) off_s = j->number(Bound::non_negative);
  if (const auto j = body.get("on_s")) on_s = j->number(Bound::non_negative);
  return {off_s, on_s};
}

void RecipeParser::parse_step(const JsonReader& step) {
  const std::string& source = step.path();
  if (!step.json().is_object() || step.json().size() != 1)
    step.fail("must be an object with exactly one key, the step kind");
  const std::string kind = step.json().begin().key();
  const JsonReader body = step.at(kind);
  if (!body.is_object()) body.object({});
  if (kind == "zero_field") {
    parse_zero_field(body, source);
  } else if (kind == "axis_sweep") {
    parse_axis_sweep(body, source);
  } else if (kind == "field") {
    parse_field(body, source);
  } else if (kind == "validate") {
    parse_validate(body, source);
  } else if (kind == "temperature") {
    parse_temperature(body, source);
  } else if (kind == "power_cycle") {
    body.object({"off_s", "on_s"});
    const auto [off_s, on_s] = power_cycle_times(body);
    add_power_cycle(off_s, on_s, "power cycle", source);
  } else if (kind == "prompt") {
    body.object({"message", "record"});
    PlannedStep s;
    s.kind = StepKind::prompt;
    s.message = body.at("message").string(true);
    if (const auto r = body.get("record")) {
      s.record = r->string(true);
      if (s.record != kAmbientTemperature)
        r->fail("unknown quantity '" + s.record + "' (known: " + kAmbientTemperature + ")");
    }
    s.label = "prompt: " + s.message;
    s.source = source;
    plan_.steps.push_back(std::move(s));
  } else if (kind == "wait") {
    body.object({"seconds"});
    PlannedStep s;
    s.kind = StepKind::wait;
    s.wait_s = body.at("seconds").number(Bound::positive);
    s.label = "wait " + format_number(s.wait_s) + " s";
    s.source = source;
    plan_.steps.push_back(std::move(s));
  } else {
    step.fail("unknown step kind '" + kind +
              "' (known: zero_field, axis_sweep, field, validate, power_cycle, prompt, wait, "
              "temperature)");
  }
}

void RecipeParser::parse_zero_field(const JsonReader& body, const std::string& source) {
  body.object({"sessions", "power_cycle", "duration_s", "samples", "settle_s", "field_tolerance_nT",
               "off_s", "on_s"});
  const std::size_t sessions = body.at("sessions").count(kMaxSessions);
  bool power_cycle = false;
  if (const auto j = body.get("power_cycle")) power_cycle = j->boolean();
  // off_s/on_s without power_cycle would be ignored: refuse rather than mislead.
  for (const char* key : {"off_s", "on_s"})
    if (!power_cycle && body.has(key)) body.at(key).fail("needs \"power_cycle\": true");
  const auto [off_s, on_s] = power_cycle_times(body);
  DwellSettings dwell = read_dwell(body, defaults_);
  if (const auto j = body.get("duration_s")) {
    if (body.has("samples")) j->fail("give duration_s or samples, not both");
    const double duration_s = j->number(Bound::positive);
    // The paper's sessions are a duration (2 min at 10 Hz); the plan counts samples, the
    // nearest whole number of them.
    const double n = std::round(duration_s * plan_.sensor.rate_hz);
    if (n < 1.0)
      j->fail(format_number(duration_s) + " s at " + format_number(plan_.sensor.rate_hz) +
              " Hz gives no samples");
    if (n > static_cast<double>(kMaxSamples))
      j->fail("gives more than " + std::to_string(kMaxSamples) + " samples");
    dwell.samples = static_cast<std::size_t>(n);
  }
  const std::string of = "/" + std::to_string(sessions);
  for (std::size_t k = 0; k < sessions; ++k) {
    const std::string n = std::to_string(k + 1) + of;
    if (power_cycle)
      add_power_cycle(off_s, on_s, "power cycle before zero-field session " + n, source);
    // Sessions are numbered across the whole plan: two zero_field blocks are different
    // power sessions, and the B0 fit groups dwells by this number.
    add_dwell(StepRole::zero_field, Vec3{0, 0, 0}, dwell, "zero field, session " + n, source,
              next_session_++);
  }
}

std::vector<double> RecipeParser::parse_levels(const JsonReader& j, bool both) const {
  std::vector<double> levels;
  if (j.is_object()) {
    j.object({"from", "to", "step"});
    const JsonReader from_j = j.at("from");
    const JsonReader to_j = j.at("to");
    const double from = from_j.number();
    const double to = to_j.number();
    const double step = j.at("step").number(Bound::positive);
    if (to < from) to_j.fail("must be >= from (" + format_number(from) + ")");
    if (both && !(from > 0.0)) from_j.fail("must be > 0 with polarity 'both'");
    const double span = (to - from) / step;
    if (span >= static_cast<double>(kMaxLevels))
      j.fail("gives more than " + std::to_string(kMaxLevels) + " levels");
    // `to` is a level when it lies on the grid; rounding in (to - from) / step must not
    // drop it (0.1 .. 0.3 step 0.1), hence the tolerance.
    const double nearest = std::round(span);
    const bool reaches_to = std::fabs(span - nearest) <= 1e-9;
    const auto n = static_cast<std::size_t>(reaches_to ? nearest : std::floor(span));
    for (std::size_t k = 0; k < n; ++k) levels.push_back(from + static_cast<double>(k) * step);
    levels.push_back(reaches_to ? to : from + static_cast<double>(n) * step);
    within_limit(levels.front(), from_j, "level ");
    within_limit(levels.back(), to_j, "level ");
    return levels;
  }
  if (!j.json().is_array())
    j.fail(std::string("must be an array of numbers or {from, to, step}, not ") +
           common::json_type_name(j.json()));
  const std::size_t n = j.array();
  if (n > kMaxLevels) j.fail("has more than " + std::to_string(kMaxLevels) + " levels");
  for (std::size_t i = 0; i < n; ++i) {
    const JsonReader item = j[i];
    const double v = within_limit(item.number(), item, "level ");
    if (both && !(v > 0.0)) item.fail("must be > 0 with polarity 'both'");
    if (std::find(levels.begin(), levels.end(), v) != levels.end())
      item.fail("repeats level " + format_number(v) + " nT");
    levels.push_back(v);
  }
  std::sort(levels.begin(), levels.end());
  return levels;
}

void RecipeParser::parse_axis_sweep(const JsonReader& body, const std::string& source) {
  body.object(
      {"axes", "levels_nT", "polarity", "order", "settle_s", "samples", "field_tolerance_nT"});
  const JsonReader axes_j = body.at("axes");
  const std::size_t n_axes = axes_j.array();
  std::vector<std::size_t> axes;
  for (std::size_t i = 0; i < n_axes; ++i) {
    const JsonReader item = axes_j[i];
    const std::string name = item.choice({"x", "y", "z"});
    const auto axis = static_cast<std::size_t>(name[0] - 'x');
    if (std::find(axes.begin(), axes.end(), axis) != axes.end())
      item.fail("repeats axis '" + name + "'");
    axes.push_back(axis);
  }
  const bool both =
      body.has("polarity") && body.at("polarity").choice({"positive", "both"}) == "both";
  const bool up_down =
      body.has("order") && body.at("order").choice({"ascending", "up-down"}) == "up-down";
  const std::vector<double> levels = parse_levels(body.at("levels_nT"), both);
  const DwellSettings dwell = read_dwell(body, defaults_);

  // up-down climbs, then comes back down without repeating the top level, so each level
  // below the top is visited from both sides (a hysteresis check).
  struct Visit {
    double level;
    bool down;
  };
  std::vector<Visit> visits;
  for (double v : levels) visits.push_back({v, false});
  if (up_down)
    for (auto it = levels.rbegin() + 1; it < levels.rend(); ++it) visits.push_back({*it, true});
  for (std::size_t axis : axes) {
    for (const Visit& visit : visits) {
      // With polarity both, each level is followed at once by its negative, so slow drift
      // falls alike on both signs instead of on one half of the sweep.
      for (double sign : both ? std::vector<double>{1.0, -1.0} : std::vector<double>{1.0}) {
        Vec3 field{0, 0, 0};
        field[axis] = sign * visit.level;
        add_dwell(StepRole::fit, field, dwell,
                  std::string(kAxisNames[axis]) + " = " + format_number(field[axis]) + " nT" +
                      (visit.down ? " (down)" : ""),
                  source);
      }
    }
  }
}

void RecipeParser::parse_field(const JsonReader& body, const std::string& source) {
  body.object({"field_nT", "role", "settle_s", "samples", "field_tolerance_nT"});
  const Vec3 field = field_vector(body.at("field_nT"));
  const StepRole role = body.has("role") && body.at("role").choice({"fit", "check"}) == "check"
                            ? StepRole::check
                            : StepRole::fit;
  add_dwell(
      role, field, read_dwell(body, defaults_),
      std::string(role == StepRole::check ? "check " : "field ") + format_vector(field) + " nT",
      source);
}

void RecipeParser::parse_validate(const JsonReader& body, const std::string& source) {
  body.object({"vectors_nT", "limit_per_axis_nT", "decision_rule", "settle_s", "samples",
               "field_tolerance_nT"});
  if (const auto r = body.get("decision_rule")) {
    std::vector<std::string> names;
    for (const auto rule : calib::all_decision_rules()) names.emplace_back(calib::to_string(rule));
    const auto rule = *calib::decision_rule_from_string(r->choice(names));
    if (rule_source_ && rule != plan_.analysis.decision_rule)
      r->fail("'" + std::string(calib::to_string(rule)) + "' differs from the rule '" +
              calib::to_string(plan_.analysis.decision_rule) + "' of " + *rule_source_ +
              ": a run's validation is judged under one decision rule");
    plan_.analysis.decision_rule = rule;
    rule_source_ = r->path();
  }
  const JsonReader vectors = body.at("vectors_nT");
  const std::size_t n = vectors.array();
  std::vector<Vec3> fields;
  for (std::size_t i = 0; i < n; ++i) fields.push_back(field_vector(vectors[i]));
  const double limit = body.at("limit_per_axis_nT").number(Bound::positive);
  const DwellSettings dwell = read_dwell(body, defaults_);
  for (const Vec3& f : fields)
    add_dwell(StepRole::validation, f, dwell, "validate " + format_vector(f) + " nT", source, -1,
              limit);
}

}  // namespace hb::sequencer::detail

namespace hb::sequencer::detail {

namespace {
constexpr double kRoom_C = 23.0;  // where a thermal run's chamber starts, for the estimate
}  // namespace

// A list of plateaus, each a soak (a wait that holds the chamber) followed by the inner steps
// expanded again, every one of them tagged with the plateau it runs in.
void RecipeParser::parse_temperature(const JsonReader& body, const std::string& source) {
  if (in_temperature_) body.fail("a temperature step cannot hold another");
  body.object({"plateaus_C", "ramp_C_per_min", "soak", "steps"});
  const JsonReader plateaus_j = body.at("plateaus_C");
  const std::size_t n = plateaus_j.array();
  if (n > 100) plateaus_j.fail("has more than 100 plateaus");
  // The sensor's operating range (which the chamber's driver enforces again): a plateau beyond
  // it is refused here, before anything moves.
  const auto* facts = instruments::find_sensor_model(plan_.sensor.model);
  const auto& sensor = facts ? *facts : instruments::kHmr2300;
  std::vector<double> plateaus;
  for (std::size_t i = 0; i < n; ++i) {
    const double t = plateaus_j[i].number();
    if (t < sensor.operating_min_C || t > sensor.operating_max_C)
      plateaus_j[i].fail(format_number(t) + " °C is outside the sensor's operating range, " +
                         format_number(sensor.operating_min_C) + ".." +
                         format_number(sensor.operating_max_C) + " °C");
    plateaus.push_back(t);
  }
  Soak base;
  if (const auto j = body.get("ramp_C_per_min")) base.ramp_C_per_min = j->number(Bound::positive);
  double timeout_min = 240.0;
  if (const auto soak = body.get("soak")) {
    soak->object({"within_C", "stable_min", "dut_lag_min", "timeout_min"});
    if (const auto j = soak->get("within_C")) base.within_C = j->number(Bound::positive);
    if (const auto j = soak->get("stable_min"))
      base.stable_s = 60.0 * j->number(Bound::non_negative);
    if (const auto j = soak->get("dut_lag_min"))
      base.dut_lag_s = 60.0 * j->number(Bound::non_negative);
    if (const auto j = soak->get("timeout_min")) timeout_min = j->number(Bound::positive);
  }
  const JsonReader steps = body.at("steps");
  const std::size_t n_steps = steps.array();
  in_temperature_ = true;
  double from_C = kRoom_C;
  for (std::size_t k = 0; k < n; ++k) {
    Soak soak = base;
    soak.plateau = static_cast<int>(k);
    soak.plateaus = static_cast<int>(n);
    soak.setpoint_C = plateaus[k];
    soak.from_C = from_C;
    // The timeout counts from the soak's start, so the ramp is given its own time on top.
    soak.max_s = 60.0 * timeout_min + std::abs(plateaus[k] - from_C) / soak.ramp_C_per_min * 60.0;
    PlannedStep s;
    s.kind = StepKind::wait;
    s.soak = soak;
    s.wait_s = soak.stable_s + soak.dut_lag_s;
    s.label = "soak at " + format_number(plateaus[k]) + " °C (plateau " + std::to_string(k + 1) +
              "/" + std::to_string(n) + ")";
    s.source = source;
    s.plateau = soak.plateau;
    s.plateau_C = soak.setpoint_C;
    const std::size_t first = plan_.steps.size();
    plan_.steps.push_back(std::move(s));
    for (std::size_t i = 0; i < n_steps; ++i) parse_step(steps[i]);
    for (std::size_t i = first + 1; i < plan_.steps.size(); ++i) {
      plan_.steps[i].plateau = soak.plateau;
      plan_.steps[i].plateau_C = soak.setpoint_C;
      plan_.steps[i].label += " @ " + format_number(plateaus[k]) + " °C";
    }
    from_C = plateaus[k];
  }
  in_temperature_ = false;
}

}  // namespace hb::sequencer::detail
