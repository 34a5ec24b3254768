#include "hb/calib/names.hpp"

namespace hb::calib {

const char* to_string(Model model) {
  switch (model) {
    case Model::paper:
      return "paper";
    case Model::paper_no_b:
      return "paper-no-b";
    case Model::affine:
      return "affine";
  }
  return "unknown";
}

std::vector<Model> all_models() { return {Model::paper, Model::paper_no_b, Model::affine}; }

std::optional<Model> model_from_string(std::string_view name) {
  for (Model m : all_models()) {
    if (name == to_string(m)) return m;
  }
  return std::nullopt;
}

std::string known_models() {
  std::string out;
  for (Model m : all_models()) out += (out.empty() ? "" : ", ") + std::string(to_string(m));
  return out;
}

const char* to_string(Estimator estimator) {
  return estimator == Estimator::paper ? "paper" : "session-referenced";
}

std::optional<Estimator> estimator_from_string(std::string_view name) {
  for (Estimator e : all_estimators())
    if (name == to_string(e)) return e;
  return std::nullopt;
}

std::vector<Estimator> all_estimators() {
  return {Estimator::session_referenced, Estimator::paper};
}

std::string known_estimators() {
  std::string out;
  for (Estimator e : all_estimators()) out += (out.empty() ? "" : ", ") + std::string(to_string(e));
  return out;
}

const char* to_string(DecisionRule rule) {
  switch (rule) {
    case DecisionRule::guarded:
      return "guarded";
    case DecisionRule::simple:
      return "simple";
    case DecisionRule::non_binary:
      return "non-binary";
  }
  return "unknown";
}

std::optional<DecisionRule> decision_rule_from_string(std::string_view name) {
  for (DecisionRule r : all_decision_rules())
    if (name == to_string(r)) return r;
  return std::nullopt;
}

std::vector<DecisionRule> all_decision_rules() {
  return {DecisionRule::guarded, DecisionRule::simple, DecisionRule::non_binary};
}

const char* to_string(Role role) {
  switch (role) {
    case Role::zero_field:
      return "zero_field";
    case Role::fit:
      return "fit";
    case Role::check:
      return "check";
    case Role::validation:
      return "validation";
  }
  return "unknown";
}

std::optional<Role> role_from_string(std::string_view name) {
  for (Role r : {Role::zero_field, Role::fit, Role::check, Role::validation})
    if (name == to_string(r)) return r;
  return std::nullopt;
}

const char* axis_name(int axis) {
  static constexpr const char* kNames[] = {"x", "y", "z"};
  return axis >= 0 && axis < 3 ? kNames[axis] : "?";
}

}  // namespace hb::calib
