#pragma once
// The recipe parser's state between the document's parts (recipe.cpp) and its step kinds
// (recipe_steps.cpp). Internal to the sequencer.
#include <cstddef>
#include <optional>
#include <string>
#include <vector>

#include "hb/common/json_reader.hpp"
#include "hb/sequencer/plan.hpp"

namespace hb::sequencer::detail {

using common::Bound;
using common::JsonReader;

// Bounds that keep a typo ("step": 0.0001) from expanding into a plan nobody meant.
inline constexpr std::size_t kMaxSamples = 1000000000;
inline constexpr std::size_t kMaxSessions = 10000;
inline constexpr std::size_t kMaxLevels = 10000;
// A plan past this is refused: the station lists, checks and predicts every recipe of its
// folder, and a plan of this many steps already runs for days.
inline constexpr std::size_t kMaxPlanSteps = 100000;
// The prediction fits the plan once per power session and axis (how each session's offset
// reaches the validation), so its time grows with sessions × steps; 200 power cycles (the
// paper makes 10) keep it linear in the steps, a second or two at the step limit.
inline constexpr std::size_t kMaxPowerCycles = 200;

// What a dwell gets when neither the step nor the recipe's `defaults` say: the paper's 2 s
// settle and 100 samples per level, and 5 nT, about one HMR2300 count (6.667 nT) of field
// error, as the coil's settled tolerance.
struct DwellSettings {
  double settle_s = 2.0;
  std::size_t samples = 100;
  double field_tolerance_nT = 5.0;
};

std::string format_number(double v);
std::string format_vector(const Vec3& v);

class RecipeParser {
 public:
  explicit RecipeParser(std::string file) : file_(std::move(file)) {}
  Plan parse(const JsonReader& doc);

 private:
  // recipe.cpp
  void parse_sensor(const JsonReader& s);
  void parse_analysis(const std::optional<JsonReader>& a);
  std::optional<std::string> model_shortfall(const std::string& model) const;

  // recipe_steps.cpp
  void parse_step(const JsonReader& step);
  void parse_zero_field(const JsonReader& body, const std::string& source);
  void parse_axis_sweep(const JsonReader& body, const std::string& source);
  void parse_field(const JsonReader& body, const std::string& source);
  void parse_validate(const JsonReader& body, const std::string& source);
  void parse_temperature(const JsonReader& body, const std::string& source);
  std::vector<double> parse_levels(const JsonReader& j, bool both) const;
  std::pair<double, double> power_cycle_times(const JsonReader& body) const;
  DwellSettings read_dwell(const JsonReader& obj, DwellSettings base) const;
  double within_limit(double v, const JsonReader& where, const char* what) const;
  Vec3 field_vector(const JsonReader& j) const;
  void add_dwell(StepRole role, const Vec3& field, const DwellSettings& d, std::string label,
                 const std::string& source, int session = -1, double limit_per_axis_nT = 0.0);
  void add_power_cycle(double off_s, double on_s, std::string label, const std::string& source);

  std::string file_;
  Plan plan_;
  DwellSettings defaults_;
  int next_session_ = 0;
  bool in_temperature_ = false;  // temperature steps do not nest
  // The validate step that named the decision rule first: one report holds one decision, so
  // every validate step must judge under the same rule.
  std::optional<std::string> rule_source_;
};

}  // namespace hb::sequencer::detail
