#pragma once
// The calibration document: what the analysis of a run finds (the fit summary, its
// uncertainty figures, the validation rows and the decision), as typed data. It is the
// contract between the analysis, which writes it into the store, and the reports, which
// read it back and render it.
#include <array>
#include <cstdint>
#include <optional>
#include <string>
#include <string_view>
#include <utility>
#include <vector>

#include <nlohmann/json.hpp>

#include "hb/calib/noise.hpp"
#include "hb/calib/types.hpp"
#include "hb/common/json_reader.hpp"

namespace hb::analysis {

using calib::Mat3;
using calib::Vec3;

// A as a metrologist reads it: per-axis scale factors, the non-orthogonality of the sensor's
// axes and their misalignment to the coil frame (docs/calibration.md gives the convention
// that composes A from them).
struct Decomposition {
  Vec3 scale = Vec3::Ones();
  Vec3 non_orthogonality_deg = Vec3::Zero();
  Vec3 misalignment_deg = Vec3::Zero();
};

// Numbers in the shape of the parameters: their uncertainties, coverage factors or degrees
// of freedom, key for key.
struct ParameterFigures {
  Vec3 B0_nT = Vec3::Zero();
  Vec3 b_nT = Vec3::Zero();
  Mat3 b_ij_nT = Mat3::Zero();
  Mat3 A = Mat3::Zero();
  std::optional<Decomposition> decomposition;
};

// Something the analysis found that a reader must know: saturation, a single zero-field
// session, lack of fit, hysteresis, ...
struct Diagnostic {
  std::string code;  // saturation | single_session | lack_of_fit | hysteresis | ...
  std::string message;
  std::optional<int> step;  // the plan index it concerns, if one
};

// One family of sources of the uncertainty budget ("line fits", "zero-field sessions",
// "coil constant", ...): its covariance over the 21 parameters (calib/uncertainty.hpp's order)
// and its degrees of freedom (the smallest of the family's; none: infinite, Type B).
struct BudgetSource {
  std::string source;
  std::string type;  // "A" | "B"
  std::optional<double> dof;
  Eigen::Matrix<double, 21, 21> covariance = Eigen::Matrix<double, 21, 21>::Zero();
  std::vector<int> undetermined;  // parameters it bears on but cannot evaluate
  std::string group;  // sources of one spread share it (calib::CovarianceComponent::group)
};

// The sensor's power-up repeatability (σ of the offset each power-up draws): what every
// corrected reading carries after a fresh power-up, whatever the calibration.
struct Repeatability {
  std::optional<Vec3> sd_nT;  // none: not determined
  std::optional<double> dof;  // none: infinite (the station's figure)
  std::string source;         // "zero-field sessions" | "station" | "not determined"
};

struct NoiseFigures {
  Vec3 sample_sd_nT = Vec3::Zero();  // within-dwell sd pooled over the dwells used
  double dof = 0.0;
  // From the zero-field sessions' readings: white level, Allan deviation, drift (none in a
  // document of an older bench, or without zero-field sessions).
  std::optional<calib::NoiseCharacter> character;
};

// What the analysis stores for each fit (the fits table's parameters_json), and reads back.
// Where a calibration holds: per axis, the intervals of field its fit dwells spanned. The paper
// models' correction subtracts every b_ij whatever the field, and b_ij was measured only with
// a field on axis j, so each sign's span stands apart and fields near zero on an axis are
// outside; the affine model is one line through every point, zero included.
struct Validity {
  std::array<std::vector<std::pair<double, double>>, 3> ranges_nT;
  // A thermal run's: the sensor temperatures its plateaus spanned, °C.
  std::optional<std::pair<double, double>> temperature_C;
  // Every component of a corrected field within a range of its axis (bounds included).
  bool covers(const Vec3& B_nT) const;
  // "x: −5000 to −500 and 500 to 5000 nT; y: …", for a person.
  std::string text() const;
  nlohmann::json to_json() const;
  static Validity from_json(const common::JsonReader& j);
};
// From the applied fields of the fit dwells a model used.
Validity validity_of(calib::Model model, const std::vector<Vec3>& fit_fields_nT);

// A thermal run's temperature model (docs/calibration.md "Temperature"): each axis's offset and
// scale linear in the sensor's temperature about T_ref, with U at 95 %.
struct Tempco {
  double T_ref_C = 20.0;
  double min_C = 0.0, max_C = 0.0;
  int plateaus = 0;
  Vec3 offset_nT_per_C = Vec3::Zero();
  Vec3 scale_ppm_per_C = Vec3::Zero();
  Vec3 offset_U_nT_per_C = Vec3::Zero();
  Vec3 scale_U_ppm_per_C = Vec3::Zero();
};

struct FitSummary {
  Vec3 B0_nT = Vec3::Zero();  // the offset o for an affine fit
  Vec3 b_nT = Vec3::Zero();
  std::optional<Mat3> b_ij_nT;
  Mat3 A = Mat3::Identity();
  // 1σ
  Vec3 B0_sigma_nT = Vec3::Zero();
  Vec3 b_sigma_nT = Vec3::Zero();
  Mat3 b_ij_sigma_nT = Mat3::Zero();
  Mat3 A_sigma = Mat3::Zero();
  std::vector<Vec3> session_means_nT;
  Vec3 session_spread_sd_nT = Vec3::Zero();
  double cond_A = 1.0;
  Mat3 residual_rms_nT = Mat3::Zero();
  Vec3 residual_rms_axis_nT = Vec3::Zero();
  std::optional<double> loo_cv_rms_nT;  // none when some step determines its own prediction
  std::size_t n_steps = 0;
  // The uncertainty budget, where the analysis computed one (docs/calibration.md): expanded
  // uncertainties U at 95 % coverage and their coverage factors k, and the values' metrological
  // reading of A.
  std::optional<Decomposition> decomposition;
  std::optional<ParameterFigures> expanded;
  std::optional<ParameterFigures> coverage_factors;
  std::vector<Diagnostic> diagnostics;
  // How the intercepts were referenced (none in a fit stored
  // before estimators existed).
  std::optional<calib::Estimator> estimator;
  std::optional<Decomposition> decomposition_sigma;  // 1σ of the decomposition
  std::optional<ParameterFigures> degrees_of_freedom;
  std::vector<BudgetSource> budget;
  std::optional<Repeatability> repeatability;
  std::optional<NoiseFigures> noise;
  std::optional<Validity> validity;  // none in a fit stored before it was kept
  // A thermal run's; its parameters above are those at the plateau nearest T_ref.
  std::optional<Tempco> tempco;
  std::optional<double> reference_C;  // that plateau's temperature

  nlohmann::json to_json() const;
  static FitSummary from_json(const nlohmann::json& stored, const std::string& where);
};

// A validation vector's (or a validation's) decision under its rule, best first. The binary
// rules give pass or fail only; the non-binary rule also says on which side of the limit a
// decision within the uncertainty falls.
enum class Decision { pass, conditional_pass, conditional_fail, fail };
// "pass", "conditional_pass", "conditional_fail", "fail": the words JSON and the store hold.
const char* to_string(Decision d);
std::optional<Decision> decision_from_string(std::string_view s);
// "PASS", "CONDITIONAL PASS", "CONDITIONAL FAIL", "FAIL": the words a person reads.
const char* headline(Decision d);
// Whether a decision is on the conforming side (pass, conditional pass): what the exit
// status and `passed` follow.
bool conforms(Decision d);

struct ValidationRow {
  Vec3 true_nT = Vec3::Zero();
  Vec3 measured_nT = Vec3::Zero();
  Vec3 corrected_nT = Vec3::Zero();
  Vec3 error_nT = Vec3::Zero();
  double error_modulus_nT = 0.0;
  double limit_per_axis_nT = 0.0;
  bool passed = false;
  std::optional<Vec3> U_nT;  // expanded uncertainty of the corrected vector, where known
  // Under the validation's rule; none in a validation stored before decisions existed.
  std::optional<Decision> decision;
  // "in-session" (the vector was measured in a power session the calibration used) or
  // "after a fresh power-up"; empty in a validation stored before kinds existed.
  std::string kind;
  // A thermal run's: the sensor's temperature at the vector's dwell, which the temperature
  // model corrected it at.
  std::optional<double> temperature_C;
};

struct ValidationFigures {
  double limit_per_axis_nT = 0.0;  // the strictest of the vectors' limits
  // The validation's one decision, the worst of its vectors', under `rule`; `passed` is
  // decision == pass.
  calib::DecisionRule rule = calib::DecisionRule::guarded;
  Decision decision = Decision::fail;
  bool passed = false;
  double max_axis_error_nT = 0.0;
  double mean_modulus_nT = 0.0;
  double max_modulus_nT = 0.0;
};

struct Validation {
  ValidationFigures figures;
  std::vector<ValidationRow> vectors;
};

// A fit's expanded uncertainties where the analysis gave them, else twice its 1σ: bands and
// drifts keep a coverage near 95 % either way.
ParameterFigures expanded_or_2sigma(const FitSummary& f);

// The rule in words, as a certificate's statement of conformity names it.
std::string describe(calib::DecisionRule rule);
// A vector's decision (docs/calibration.md "Decision rules"), per axis and then the worst axis:
//   guarded:    pass when |e_i| + U_i <= limit, else fail; fail when U is not determined,
//               since conformity cannot then be shown;
//   simple:     pass when |e_i| <= limit, else fail; U plays no part;
//   non-binary: pass when |e_i| + U_i <= limit, conditional pass when |e_i| <= limit,
//               conditional fail when |e_i| - U_i <= limit, fail beyond; without U,
//               conditional pass or conditional fail as |e_i| is within the limit or not.
Decision decide(calib::DecisionRule rule, const Vec3& error_nT, const std::optional<Vec3>& U_nT,
                double limit_per_axis_nT);
// The worst of the vectors' decisions; none for a validation without vectors.
std::optional<Decision> overall_decision(const Validation& v);
// "in-session", "after a fresh power-up", "mixed", or "" when the rows do not say.
std::string overall_kind(const Validation& v);
// RMS of the per-axis errors over the vectors, per axis.
Vec3 rms_error_nT(const Validation& v);

}  // namespace hb::analysis
