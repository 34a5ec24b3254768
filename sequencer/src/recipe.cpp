#include "hb/sequencer/recipe.hpp"

#include <algorithm>
#include <array>
#include <cerrno>
#include <cmath>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <initializer_list>
#include <iomanip>
#include <nlohmann/json.hpp>
#include <optional>
#include <set>
#include <sstream>
#include <string_view>
#include <utility>
#include <vector>

namespace hb::sequencer {

namespace {

// Ordered, so that the first unknown key reported is the first one in the file.
using Json = nlohmann::ordered_json;

// What a dwell gets when neither the step nor the recipe's `defaults` say (recipes.md):
// the paper's 2 s settle and 100 samples per level, and 5 nT, about one HMR2300 count
// (6.667 nT) of field error, as the coil's settled tolerance.
constexpr double kDefaultSettle_s = 2.0;
constexpr std::size_t kDefaultSamples = 100;
constexpr double kDefaultFieldTolerance_nT = 5.0;
// Without `limits`, the simulator's and the controller's default field_limit_nT
// (simulation.md, coil-controller-modbus.md registers 13-14).
constexpr double kDefaultMaxField_nT = 100000.0;
// DUT power cycle: 1 s off lets the supply discharge; 2 s on covers the HMR2300's start-up.
constexpr double kDefaultOff_s = 1.0;
constexpr double kDefaultOn_s = 2.0;
// Bounds that keep a typo ("step": 0.0001) from expanding into a plan nobody meant.
constexpr std::size_t kMaxSamples = 1000000000;
constexpr std::size_t kMaxSessions = 10000;
constexpr std::size_t kMaxLevels = 10000;

// HMR2300 `*ddR=nnn` rates (hmr2300-serial.md).
const std::vector<double> kHmr2300Rates{10, 20, 25, 30, 40, 50, 60, 100, 123, 154};
// Fastest rate per format the link carries at 19200 baud; faster settings return wrong
// readings (hmr2300-serial.md, "Scale and limits"). The baud rate lives in the instrument
// URI, not the recipe, so check time can only hold a recipe to the faster link.
constexpr double kMaxAsciiRate_hz = 50.0;
constexpr double kMaxBinaryRate_hz = 154.0;

constexpr std::array<const char*, 3> kModels{"paper", "paper-no-b", "affine"};
constexpr std::array<const char*, 3> kAxisNames{"x", "y", "z"};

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

std::string join_numbers(const std::vector<double>& values) {
  std::string s;
  for (double v : values) s += (s.empty() ? "" : ", ") + format_number(v);
  return s;
}

std::string key_path(const std::string& parent, std::string_view key) {
  return parent.empty() ? std::string(key) : parent + "." + std::string(key);
}

std::string index_path(const std::string& parent, std::size_t i) {
  return parent + "[" + std::to_string(i) + "]";
}

const char* json_type(const Json& j) {
  if (j.is_object()) return "an object";
  if (j.is_array()) return "an array";
  if (j.is_string()) return "a string";
  if (j.is_boolean()) return "a boolean";
  if (j.is_number()) return "a number";
  return "null";
}

// Parses with a callback that refuses duplicate keys: nlohmann keeps the last value
// silently, which would let a pasted-over key change a run as quietly as a typo.
Json parse_json(const std::string& text, const std::string& file) {
  struct Frame {
    bool array = false;
    std::size_t index = 0;
    std::string path;
    std::string key;
    std::set<std::string> keys;
  };
  std::vector<Frame> stack;
  std::optional<RecipeError> duplicate;
  auto child_path = [&stack]() -> std::string {
    if (stack.empty()) return "";
    const Frame& f = stack.back();
    return f.array ? index_path(f.path, f.index) : key_path(f.path, f.key);
  };
  Json::parser_callback_t callback = [&](int, nlohmann::json::parse_event_t event, Json& parsed) {
    using E = nlohmann::json::parse_event_t;
    switch (event) {
      case E::object_start:
      case E::array_start:
        stack.push_back(Frame{event == E::array_start, 0, child_path(), {}, {}});
        break;
      case E::key: {
        Frame& f = stack.back();
        f.key = parsed.get<std::string>();
        if (!f.keys.insert(f.key).second && !duplicate) {
          duplicate.emplace(file, f.path, "duplicate key '" + f.key + "'");
        }
        break;
      }
      case E::object_end:
      case E::array_end:
        stack.pop_back();
        if (!stack.empty() && stack.back().array) ++stack.back().index;
        break;
      case E::value:
        if (!stack.empty() && stack.back().array) ++stack.back().index;
        break;
    }
    return true;
  };
  Json doc;
  try {
    doc = Json::parse(text, callback, /*allow_exceptions=*/true, /*ignore_comments=*/false);
  } catch (const nlohmann::json::parse_error& e) {
    // what() is "[json.exception.parse_error.101] parse error at line 3, column 5: ...";
    // keep nlohmann's position and message, drop its exception id.
    const std::string what = e.what();
    const std::string marker = "parse error ";
    const auto at = what.find(marker);
    const std::string detail =
        at == std::string::npos ? ": " + what : " " + what.substr(at + marker.size());
    throw RecipeError(file, "", "malformed JSON" + detail);
  } catch (const nlohmann::json::exception& e) {
    // A number too large for a double (1e400) is out_of_range, not parse_error.
    const std::string what = e.what();
    const auto id_end = what.find("] ");
    throw RecipeError(
        file, "",
        "malformed JSON: " + (id_end == std::string::npos ? what : what.substr(id_end + 2)));
  }
  if (duplicate) throw *duplicate;
  return doc;
}

enum class Bound { any, positive, non_negative };

struct DwellSettings {
  double settle_s = kDefaultSettle_s;
  std::size_t samples = kDefaultSamples;
  double field_tolerance_nT = kDefaultFieldTolerance_nT;
};

class RecipeParser {
 public:
  explicit RecipeParser(std::string file) : file_(std::move(file)) {}

  Plan parse(const Json& doc) {
    expect_object(doc, "");
    // First, so that a future format is refused as such, not as a list of unknown keys.
    const Json& version = required(doc, "", "format_version");
    if (!version.is_number() || version.get<double>() != 1.0) {
      fail("format_version", "must be 1 (the only format this program reads)");
    }
    check_keys(doc, "",
               {"recipe", "format_version", "description", "sensor", "defaults", "limits", "steps",
                "analysis"});
    plan_.recipe_name = string(required(doc, "", "recipe"), "recipe", true);
    if (const Json* d = member(doc, "description")) {
      plan_.description = string(*d, "description", false);
    }
    parse_sensor(required(doc, "", "sensor"), "sensor");
    if (const Json* d = member(doc, "defaults")) parse_defaults(*d, "defaults");
    plan_.max_field_nT = kDefaultMaxField_nT;
    if (const Json* l = member(doc, "limits")) {
      expect_object(*l, "limits");
      check_keys(*l, "limits", {"max_field_nT"});
      plan_.max_field_nT =
          number(required(*l, "limits", "max_field_nT"), "limits.max_field_nT", Bound::positive);
    }
    const Json& steps = array(required(doc, "", "steps"), "steps");
    for (std::size_t i = 0; i < steps.size(); ++i) parse_step(steps[i], index_path("steps", i));
    for (std::size_t i = 0; i < plan_.steps.size(); ++i) plan_.steps[i].index = i;
    parse_analysis(member(doc, "analysis"));
    return std::move(plan_);
  }

 private:
  [[noreturn]] void fail(const std::string& path, const std::string& reason) const {
    throw RecipeError(file_, path, reason);
  }

  void expect_object(const Json& j, const std::string& path) const {
    if (!j.is_object()) fail(path, std::string("must be an object, not ") + json_type(j));
  }

  void check_keys(const Json& obj, const std::string& path,
                  std::initializer_list<std::string_view> allowed) const {
    for (const auto& [key, value] : obj.items()) {
      if (std::find(allowed.begin(), allowed.end(), key) == allowed.end()) {
        fail(path, "unknown key '" + key + "'");
      }
    }
  }

  static const Json* member(const Json& obj, const char* key) {
    const auto it = obj.find(key);
    return it == obj.end() ? nullptr : &*it;
  }

  const Json& required(const Json& obj, const std::string& path, const char* key) const {
    const Json* j = member(obj, key);
    if (j == nullptr) fail(key_path(path, key), "is required");
    return *j;
  }

  double number(const Json& j, const std::string& path, Bound bound) const {
    if (!j.is_number()) fail(path, std::string("must be a number, not ") + json_type(j));
    const double v = j.get<double>();
    if (bound == Bound::positive && !(v > 0.0)) fail(path, "must be > 0");
    if (bound == Bound::non_negative && !(v >= 0.0)) fail(path, "must be >= 0");
    return v;
  }

  std::size_t count(const Json& j, const std::string& path, std::size_t max) const {
    if (!j.is_number()) fail(path, std::string("must be an integer, not ") + json_type(j));
    const double v = j.get<double>();
    if (std::floor(v) != v) fail(path, "must be an integer");
    if (v < 1.0) fail(path, "must be >= 1");
    if (v > static_cast<double>(max)) fail(path, "must be <= " + std::to_string(max));
    return static_cast<std::size_t>(v);
  }

  bool boolean(const Json& j, const std::string& path) const {
    if (!j.is_boolean()) fail(path, std::string("must be true or false, not ") + json_type(j));
    return j.get<bool>();
  }

  std::string string(const Json& j, const std::string& path, bool non_empty) const {
    if (!j.is_string()) fail(path, std::string("must be a string, not ") + json_type(j));
    std::string s = j.get<std::string>();
    if (non_empty && s.empty()) fail(path, "must not be empty");
    return s;
  }

  const Json& array(const Json& j, const std::string& path, bool non_empty = true) const {
    if (!j.is_array()) fail(path, std::string("must be an array, not ") + json_type(j));
    if (non_empty && j.empty()) fail(path, "must not be empty");
    return j;
  }

  double within_limit(double v, const std::string& path, const char* what) const {
    if (std::fabs(v) > plan_.max_field_nT) {
      fail(path, what + format_number(v) + " nT beyond limits.max_field_nT (" +
                     format_number(plan_.max_field_nT) + ")");
    }
    return v;
  }

  Vec3 field_vector(const Json& j, const std::string& path) const {
    if (!j.is_array() || j.size() != 3) fail(path, "must be an array of 3 numbers [x, y, z]");
    Vec3 v{};
    for (std::size_t i = 0; i < 3; ++i) {
      const std::string p = index_path(path, i);
      v[i] = within_limit(number(j[i], p, Bound::any), p, "");
    }
    return v;
  }

  void parse_sensor(const Json& s, const std::string& path) {
    expect_object(s, path);
    check_keys(s, path, {"model", "rate_hz", "format"});
    plan_.sensor.model = string(required(s, path, "model"), key_path(path, "model"), true);
    const std::vector<double> rates = offered_rates_hz(plan_.sensor.model);
    if (rates.empty()) {
      fail(key_path(path, "model"),
           "unknown sensor model '" + plan_.sensor.model + "' (known: HMR2300, HMR2300R)");
    }
    const std::string rate_path = key_path(path, "rate_hz");
    const double rate = number(required(s, path, "rate_hz"), rate_path, Bound::positive);
    if (std::find(rates.begin(), rates.end(), rate) == rates.end()) {
      fail(rate_path, "rate " + format_number(rate) + " Hz not offered by " + plan_.sensor.model +
                          " (offers " + join_numbers(rates) + ")");
    }
    plan_.sensor.rate_hz = rate;
    const std::string format_path = key_path(path, "format");
    const std::string format = string(required(s, path, "format"), format_path, false);
    if (format == "ascii") {
      plan_.sensor.format = instruments::OutputFormat::ascii;
    } else if (format == "binary") {
      plan_.sensor.format = instruments::OutputFormat::binary;
    } else {
      fail(format_path, "must be 'ascii' or 'binary', not '" + format + "'");
    }
    const bool ascii = plan_.sensor.format == instruments::OutputFormat::ascii;
    const double max_rate = ascii ? kMaxAsciiRate_hz : kMaxBinaryRate_hz;
    if (rate > max_rate) {
      fail(rate_path, "rate " + format_number(rate) + " Hz in " + format +
                          " is more than the serial link carries at 19200 baud (" + format +
                          " up to " + format_number(max_rate) + " Hz)");
    }
  }

  void parse_defaults(const Json& d, const std::string& path) {
    expect_object(d, path);
    check_keys(d, path, {"settle_s", "samples", "field_tolerance_nT"});
    defaults_ = read_dwell(d, path, defaults_);
  }

  // The dwell overrides every dwell-producing step (and `defaults`) accepts.
  DwellSettings read_dwell(const Json& obj, const std::string& path, DwellSettings base) const {
    if (const Json* j = member(obj, "settle_s")) {
      base.settle_s = number(*j, key_path(path, "settle_s"), Bound::non_negative);
    }
    if (const Json* j = member(obj, "samples")) {
      base.samples = count(*j, key_path(path, "samples"), kMaxSamples);
    }
    if (const Json* j = member(obj, "field_tolerance_nT")) {
      base.field_tolerance_nT = number(*j, key_path(path, "field_tolerance_nT"), Bound::positive);
    }
    return base;
  }

  void add_dwell(StepRole role, const Vec3& field, const DwellSettings& d, std::string label,
                 const std::string& source, int session = -1, double limit_per_axis_nT = 0.0) {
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

  void add_power_cycle(double off_s, double on_s, std::string label, const std::string& source) {
    PlannedStep s;
    s.kind = StepKind::power_cycle;
    s.label = std::move(label);
    s.source = source;
    s.off_s = off_s;
    s.on_s = on_s;
    plan_.steps.push_back(std::move(s));
  }

  void parse_step(const Json& step, const std::string& source) {
    if (!step.is_object() || step.size() != 1) {
      fail(source, "must be an object with exactly one key, the step kind");
    }
    const std::string kind = step.begin().key();
    const Json& body = step.begin().value();
    const std::string path = key_path(source, kind);
    expect_object(body, path);
    if (kind == "zero_field") {
      parse_zero_field(body, path, source);
    } else if (kind == "axis_sweep") {
      parse_axis_sweep(body, path, source);
    } else if (kind == "field") {
      parse_field(body, path, source);
    } else if (kind == "validate") {
      parse_validate(body, path, source);
    } else if (kind == "power_cycle") {
      check_keys(body, path, {"off_s", "on_s"});
      const auto [off_s, on_s] = power_cycle_times(body, path);
      add_power_cycle(off_s, on_s, "power cycle", source);
    } else if (kind == "prompt") {
      check_keys(body, path, {"message"});
      PlannedStep s;
      s.kind = StepKind::prompt;
      s.message = string(required(body, path, "message"), key_path(path, "message"), true);
      s.label = "prompt: " + s.message;
      s.source = source;
      plan_.steps.push_back(std::move(s));
    } else if (kind == "wait") {
      check_keys(body, path, {"seconds"});
      PlannedStep s;
      s.kind = StepKind::wait;
      s.wait_s =
          number(required(body, path, "seconds"), key_path(path, "seconds"), Bound::positive);
      s.label = "wait " + format_number(s.wait_s) + " s";
      s.source = source;
      plan_.steps.push_back(std::move(s));
    } else {
      fail(source, "unknown step kind '" + kind +
                       "' (known: zero_field, axis_sweep, field, validate, power_cycle, "
                       "prompt, wait)");
    }
  }

  std::pair<double, double> power_cycle_times(const Json& body, const std::string& path) const {
    double off_s = kDefaultOff_s;
    double on_s = kDefaultOn_s;
    if (const Json* j = member(body, "off_s")) {
      off_s = number(*j, key_path(path, "off_s"), Bound::non_negative);
    }
    if (const Json* j = member(body, "on_s")) {
      on_s = number(*j, key_path(path, "on_s"), Bound::non_negative);
    }
    return {off_s, on_s};
  }

  void parse_zero_field(const Json& body, const std::string& path, const std::string& source) {
    check_keys(body, path,
               {"sessions", "power_cycle", "duration_s", "samples", "settle_s",
                "field_tolerance_nT", "off_s", "on_s"});
    const std::size_t sessions =
        count(required(body, path, "sessions"), key_path(path, "sessions"), kMaxSessions);
    bool power_cycle = false;
    if (const Json* j = member(body, "power_cycle")) {
      power_cycle = boolean(*j, key_path(path, "power_cycle"));
    }
    // off_s/on_s without power_cycle would be ignored: refuse rather than mislead.
    for (const char* key : {"off_s", "on_s"}) {
      if (!power_cycle && member(body, key) != nullptr) {
        fail(key_path(path, key), "needs \"power_cycle\": true");
      }
    }
    const auto [off_s, on_s] = power_cycle_times(body, path);
    DwellSettings dwell = read_dwell(body, path, defaults_);
    if (const Json* j = member(body, "duration_s")) {
      const std::string dpath = key_path(path, "duration_s");
      if (member(body, "samples") != nullptr) {
        fail(dpath, "give duration_s or samples, not both");
      }
      const double duration_s = number(*j, dpath, Bound::positive);
      // The paper's sessions are a duration (2 min at 10 Hz); the plan counts samples, the
      // nearest whole number of them.
      const double n = std::round(duration_s * plan_.sensor.rate_hz);
      if (n < 1.0) {
        fail(dpath, format_number(duration_s) + " s at " + format_number(plan_.sensor.rate_hz) +
                        " Hz gives no samples");
      }
      if (n > static_cast<double>(kMaxSamples)) {
        fail(dpath, "gives more than " + std::to_string(kMaxSamples) + " samples");
      }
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

  std::vector<double> parse_levels(const Json& j, const std::string& path, bool both) const {
    std::vector<double> levels;
    if (j.is_object()) {
      check_keys(j, path, {"from", "to", "step"});
      const std::string from_path = key_path(path, "from");
      const std::string to_path = key_path(path, "to");
      const double from = number(required(j, path, "from"), from_path, Bound::any);
      const double to = number(required(j, path, "to"), to_path, Bound::any);
      const double step =
          number(required(j, path, "step"), key_path(path, "step"), Bound::positive);
      if (to < from) fail(to_path, "must be >= from (" + format_number(from) + ")");
      if (both && !(from > 0.0)) fail(from_path, "must be > 0 with polarity 'both'");
      const double span = (to - from) / step;
      if (span >= static_cast<double>(kMaxLevels)) {
        fail(path, "gives more than " + std::to_string(kMaxLevels) + " levels");
      }
      // `to` is a level when it lies on the grid; rounding in (to - from) / step must not
      // drop it (0.1 .. 0.3 step 0.1), hence the tolerance.
      const double nearest = std::round(span);
      const bool reaches_to = std::fabs(span - nearest) <= 1e-9;
      const auto n = static_cast<std::size_t>(reaches_to ? nearest : std::floor(span));
      for (std::size_t k = 0; k < n; ++k) levels.push_back(from + static_cast<double>(k) * step);
      levels.push_back(reaches_to ? to : from + static_cast<double>(n) * step);
      within_limit(levels.front(), from_path, "level ");
      within_limit(levels.back(), to_path, "level ");
      return levels;
    }
    if (!j.is_array()) {
      fail(path,
           std::string("must be an array of numbers or {from, to, step}, not ") + json_type(j));
    }
    array(j, path);
    if (j.size() > kMaxLevels) {
      fail(path, "has more than " + std::to_string(kMaxLevels) + " levels");
    }
    for (std::size_t i = 0; i < j.size(); ++i) {
      const std::string p = index_path(path, i);
      const double v = within_limit(number(j[i], p, Bound::any), p, "level ");
      if (both && !(v > 0.0)) fail(p, "must be > 0 with polarity 'both'");
      if (std::find(levels.begin(), levels.end(), v) != levels.end()) {
        fail(p, "repeats level " + format_number(v) + " nT");
      }
      levels.push_back(v);
    }
    std::sort(levels.begin(), levels.end());
    return levels;
  }

  void parse_axis_sweep(const Json& body, const std::string& path, const std::string& source) {
    check_keys(
        body, path,
        {"axes", "levels_nT", "polarity", "order", "settle_s", "samples", "field_tolerance_nT"});
    const std::string axes_path = key_path(path, "axes");
    const Json& axes_json = array(required(body, path, "axes"), axes_path);
    std::vector<std::size_t> axes;
    for (std::size_t i = 0; i < axes_json.size(); ++i) {
      const std::string p = index_path(axes_path, i);
      const std::string name = string(axes_json[i], p, false);
      const auto it = std::find(kAxisNames.begin(), kAxisNames.end(), name);
      if (it == kAxisNames.end()) fail(p, "must be 'x', 'y' or 'z', not '" + name + "'");
      const auto axis = static_cast<std::size_t>(it - kAxisNames.begin());
      if (std::find(axes.begin(), axes.end(), axis) != axes.end()) {
        fail(p, "repeats axis '" + name + "'");
      }
      axes.push_back(axis);
    }
    bool both = false;
    if (const Json* j = member(body, "polarity")) {
      const std::string p = key_path(path, "polarity");
      const std::string polarity = string(*j, p, false);
      if (polarity != "positive" && polarity != "both") {
        fail(p, "must be 'positive' or 'both', not '" + polarity + "'");
      }
      both = polarity == "both";
    }
    bool up_down = false;
    if (const Json* j = member(body, "order")) {
      const std::string p = key_path(path, "order");
      const std::string order = string(*j, p, false);
      if (order != "ascending" && order != "up-down") {
        fail(p, "must be 'ascending' or 'up-down', not '" + order + "'");
      }
      up_down = order == "up-down";
    }
    const std::vector<double> levels =
        parse_levels(required(body, path, "levels_nT"), key_path(path, "levels_nT"), both);
    const DwellSettings dwell = read_dwell(body, path, defaults_);

    // up-down climbs, then comes back down without repeating the top level, so each level
    // below the top is visited from both sides (a hysteresis check).
    struct Visit {
      double level;
      bool down;
    };
    std::vector<Visit> visits;
    for (double v : levels) visits.push_back({v, false});
    if (up_down) {
      for (auto it = levels.rbegin() + 1; it < levels.rend(); ++it) visits.push_back({*it, true});
    }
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

  void parse_field(const Json& body, const std::string& path, const std::string& source) {
    check_keys(body, path, {"field_nT", "role", "settle_s", "samples", "field_tolerance_nT"});
    const Vec3 field = field_vector(required(body, path, "field_nT"), key_path(path, "field_nT"));
    StepRole role = StepRole::fit;
    if (const Json* j = member(body, "role")) {
      const std::string p = key_path(path, "role");
      const std::string name = string(*j, p, false);
      if (name == "check") {
        role = StepRole::check;
      } else if (name != "fit") {
        fail(p, "must be 'fit' or 'check', not '" + name + "'");
      }
    }
    add_dwell(
        role, field, read_dwell(body, path, defaults_),
        std::string(role == StepRole::check ? "check " : "field ") + format_vector(field) + " nT",
        source);
  }

  void parse_validate(const Json& body, const std::string& path, const std::string& source) {
    check_keys(body, path,
               {"vectors_nT", "limit_per_axis_nT", "settle_s", "samples", "field_tolerance_nT"});
    const std::string vpath = key_path(path, "vectors_nT");
    const Json& vectors = array(required(body, path, "vectors_nT"), vpath);
    std::vector<Vec3> fields;
    for (std::size_t i = 0; i < vectors.size(); ++i) {
      fields.push_back(field_vector(vectors[i], index_path(vpath, i)));
    }
    const double limit = number(required(body, path, "limit_per_axis_nT"),
                                key_path(path, "limit_per_axis_nT"), Bound::positive);
    const DwellSettings dwell = read_dwell(body, path, defaults_);
    for (const Vec3& f : fields) {
      add_dwell(StepRole::validation, f, dwell, "validate " + format_vector(f) + " nT", source, -1,
                limit);
    }
  }

  void parse_analysis(const Json* a) {
    if (a != nullptr) {
      expect_object(*a, "analysis");
      check_keys(*a, "analysis", {"model", "compare"});
      if (const Json* m = member(*a, "model")) {
        plan_.analysis.model = string(*m, "analysis.model", false);
      }
    }
    check_model(plan_.analysis.model, "analysis.model");
    const Json* compare = a == nullptr ? nullptr : member(*a, "compare");
    if (compare == nullptr) return;
    // An empty list is allowed: it says "compare nothing", as its absence does.
    array(*compare, "analysis.compare", false);
    for (std::size_t i = 0; i < compare->size(); ++i) {
      const std::string p = index_path("analysis.compare", i);
      const std::string model = string((*compare)[i], p, false);
      const auto& seen = plan_.analysis.compare;
      if (model == plan_.analysis.model ||
          std::find(seen.begin(), seen.end(), model) != seen.end()) {
        fail(p, "repeats model '" + model + "'");
      }
      check_model(model, p);
      plan_.analysis.compare.push_back(model);
    }
  }

  // Refuses, before anything runs, a model the plan's dwells cannot determine
  // (calibration.md): the paper's fit needs B0 and a line per axis, affine a full-rank design.
  void check_model(const std::string& model, const std::string& path) const {
    if (std::find(kModels.begin(), kModels.end(), model) == kModels.end()) {
      fail(path, "unknown model '" + model + "' (known: paper, paper-no-b, affine)");
    }
    std::vector<const PlannedStep*> fits;
    bool zero_field = false;
    for (const PlannedStep& s : plan_.steps) {
      if (s.kind != StepKind::dwell) continue;
      zero_field = zero_field || s.role == StepRole::zero_field;
      if (s.role == StepRole::fit) fits.push_back(&s);
    }
    const std::string quoted = "model '" + model + "'";
    if (model == "affine") {
      const std::size_t r = affine_rank(fits);
      if (r < 4) {
        fail(path, quoted + " needs non-zero fit fields whose design [1, Bx, By, Bz] has rank 4" +
                       " (found rank " + std::to_string(r) + ")");
      }
      return;
    }
    if (!zero_field) fail(path, quoted + " needs a zero_field step");
    for (std::size_t axis = 0; axis < 3; ++axis) {
      std::set<double> levels;
      for (const PlannedStep* s : fits) {
        const Vec3& f = s->field_nT;
        const bool single_axis = f[(axis + 1) % 3] == 0.0 && f[(axis + 2) % 3] == 0.0;
        if (single_axis && f[axis] != 0.0) levels.insert(f[axis]);
      }
      if (levels.size() < 2) {
        fail(path, quoted + " needs at least 2 distinct non-zero single-axis levels on axis " +
                       kAxisNames[axis] + " (found " + std::to_string(levels.size()) + ")");
      }
    }
  }

  // Rank of the rows [1, Bx, By, Bz] over the non-zero fit dwells, by Gaussian elimination
  // with partial pivoting on columns scaled to unit maximum (nT and the constant 1 differ by
  // orders of magnitude).
  static std::size_t affine_rank(const std::vector<const PlannedStep*>& fits) {
    std::vector<std::array<double, 4>> rows;
    for (const PlannedStep* s : fits) {
      const Vec3& f = s->field_nT;
      if (f[0] != 0.0 || f[1] != 0.0 || f[2] != 0.0) rows.push_back({1.0, f[0], f[1], f[2]});
    }
    for (std::size_t c = 1; c < 4; ++c) {
      double scale = 0.0;
      for (const auto& row : rows) scale = std::max(scale, std::fabs(row[c]));
      if (scale > 0.0) {
        for (auto& row : rows) row[c] /= scale;
      }
    }
    std::size_t rank = 0;
    for (std::size_t c = 0; c < 4 && rank < rows.size(); ++c) {
      std::size_t pivot = rank;
      for (std::size_t r = rank; r < rows.size(); ++r) {
        if (std::fabs(rows[r][c]) > std::fabs(rows[pivot][c])) pivot = r;
      }
      if (std::fabs(rows[pivot][c]) < 1e-9) continue;
      std::swap(rows[rank], rows[pivot]);
      for (std::size_t r = rank + 1; r < rows.size(); ++r) {
        const double factor = rows[r][c] / rows[rank][c];
        for (std::size_t k = c; k < 4; ++k) rows[r][k] -= factor * rows[rank][k];
      }
      ++rank;
    }
    return rank;
  }

  std::string file_;
  Plan plan_;
  DwellSettings defaults_;
  int next_session_ = 0;
};

}  // namespace

Plan load_recipe_text(const std::string& text, const std::string& file) {
  return RecipeParser(file).parse(parse_json(text, file));
}

Plan load_recipe_file(const std::string& path) {
  return load_recipe_text(read_text_file(path), path);
}

std::string read_text_file(const std::string& path) {
  std::error_code ec;
  if (std::filesystem::is_directory(path, ec)) throw RecipeError(path, "", "is a directory");
  std::ifstream in(path, std::ios::binary);
  if (!in) throw RecipeError(path, "", std::string("cannot open: ") + std::strerror(errno));
  std::ostringstream text;
  text << in.rdbuf();
  if (in.bad()) throw RecipeError(path, "", std::string("cannot read: ") + std::strerror(errno));
  return text.str();
}

std::vector<double> offered_rates_hz(const std::string& sensor_model) {
  if (sensor_model == "HMR2300" || sensor_model == "HMR2300R") return kHmr2300Rates;
  return {};
}

}  // namespace hb::sequencer
