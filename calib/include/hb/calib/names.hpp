#pragma once
// The names the calibration shares with the rest of the bench: the models, the estimators and
// the roles of a dwell, each with its one string form. Light on purpose (no Eigen), so a
// recipe or a stored run can name them without the fit's headers.
#include <optional>
#include <string>
#include <string_view>
#include <vector>

namespace hb::calib {

enum class Model {
  paper,  // W = B0 + Σ_j b_·j [B_j ≠ 0] + A·B (paper eq. 6); correction A⁻¹(W − B0 − b)
  paper_no_b,  // same fit, correction A⁻¹(W − B0): reproduces the printed Table 1
  affine,      // W = o + M·B, 12 parameters over every non-zero fit step (beyond the paper)
};

// "paper", "paper-no-b", "affine": the names recipes, documents and the command line use.
const char* to_string(Model model);
std::optional<Model> model_from_string(std::string_view name);
// Every model, in the order above.
std::vector<Model> all_models();
// "paper, paper-no-b, affine", for messages.
std::string known_models();

// How the field-on offsets are referenced (docs/calibration.md "Estimators"). The sensor's
// offset is redrawn at every power-up, so an intercept measured against the mean of all
// zero-field sessions carries the offset of the sweep's own session; referencing it to the
// zero-field mean of that same power session removes it.
enum class Estimator {
  session_referenced,  // b_ij against the zero-field mean of the sweep's own power session
  paper,               // b_ij against B0, the mean of every session (the paper's eq. 8–10)
};
// "session-referenced", "paper".
const char* to_string(Estimator estimator);
std::optional<Estimator> estimator_from_string(std::string_view name);
// Every estimator, in the order above.
std::vector<Estimator> all_estimators();
std::string known_estimators();

// How a validation vector's error is compared with its limit, given the expanded uncertainty
// U of the corrected vector (docs/calibration.md "Decision rules"; the rules of ILAC-G8:2019).
enum class DecisionRule {
  guarded,     // binary, guard band w = U: pass only when every |e_i| + U_i <= limit
  simple,      // binary, no guard band: pass when every |e_i| <= limit (U is only reported)
  non_binary,  // pass, conditional pass, conditional fail, fail as e ± U lies against the limit
};
// "guarded", "simple", "non-binary": the names recipes and documents use.
const char* to_string(DecisionRule rule);
std::optional<DecisionRule> decision_rule_from_string(std::string_view name);
std::vector<DecisionRule> all_decision_rules();

enum class Role {
  zero_field,  // (0,0,0) dwell of one power session: B0 (paper eq. 1–3)
  fit,         // a dwell the fits use
  check,       // measured and reported, used by no fit
  validation,  // a Table-1 vector, held out of every fit
};

// "zero_field", "fit", "check", "validation": the names stored with every step.
const char* to_string(Role role);
std::optional<Role> role_from_string(std::string_view name);

// "x", "y", "z" for messages.
const char* axis_name(int axis);

}  // namespace hb::calib
