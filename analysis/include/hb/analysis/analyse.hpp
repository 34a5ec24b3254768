#pragma once
// What happens when a run completes: fit the recipe's model (and the ones it compares) on the
// stored samples, validate each against the run's Table-1 steps, and store both. Working from
// the store, not from memory, makes a fresh run, a resumed run and a re-analysis the same.
#include <string>
#include <vector>

#include "hb/analysis/document.hpp"
#include "hb/analysis/station_profile.hpp"
#include "hb/calib/fit.hpp"
#include "hb/calib/noise.hpp"
#include "hb/calib/uncertainty.hpp"
#include "hb/db/store.hpp"

namespace hb::analysis {

// What a run's analysis is told, typed, as the run stored it when it started: the models to
// fit (the first is the recipe's, the one its report shows), how the intercepts are
// referenced, and the station's Type-B terms.
struct AnalysisInputs {
  std::vector<calib::Model> models;
  calib::Estimator estimator = calib::Estimator::session_referenced;
  UncertaintyTerms terms;
  // The rule the validation's decision is taken under.
  calib::DecisionRule decision_rule = calib::DecisionRule::guarded;
  bool operator==(const AnalysisInputs&) const = default;
};
// As the store holds them, and back: InputError for a model, estimator or decision rule this
// version does not know (a run recorded by a newer bench).
db::AnalysisInputsRecord to_record(int64_t run_id, const AnalysisInputs& inputs);
AnalysisInputs from_record(const db::AnalysisInputsRecord& record);

struct ModelOutcome {
  calib::Model model = calib::Model::paper;
  int64_t fit_id = 0;
  // The validation's one decision under the inputs' rule; none when the run had no
  // validation steps.
  std::optional<Decision> decision;
};

// Fits and validates the inputs' models on run `run_id` and adds their rows. Throws
// calib::CalibError when the data cannot support a model.
std::vector<ModelOutcome> analyse_run(db::Store& store, int64_t run_id,
                                      const AnalysisInputs& inputs, const std::string& now_iso);

// How a run fits: its estimator and the station's Type-B terms. A run's analysis and bench
// check's prediction both ask here.
calib::FitOptions fit_options(calib::Estimator estimator, const UncertaintyTerms& terms);

// The calibration library's figures in the report's shape.
ParameterFigures parameter_figures(const calib::ParameterFigureSet& f,
                                   const calib::Decomposition& d);

// A completed dwell as the fits see it: its row and the statistics of its valid samples.
struct RecordedDwell {
  db::StepRecord step;
  calib::Observation observation;
  calib::NoiseSeries series;  // the valid readings, kept for zero-field dwells only
};
std::vector<RecordedDwell> recorded_dwells(db::RunReader& store, int64_t run_id);

// The zero-field and fit dwells whose readings reached the sensor's full scale: the fits leave
// them out, so a run with any is not a complete calibration. Empty for a sensor the catalog
// does not know. `text` says which steps, in words, for the run's log and the terminal.
struct Saturation {
  std::vector<int> steps;  // plan indices
  std::string text;
};
Saturation calibration_saturation(const std::vector<RecordedDwell>& dwells,
                                  const std::string& sensor_model);

// analyse_run on the run's completed dwells as recorded_dwells() read them, for a caller that
// also reports on them: every sample of the run is then read once.
std::vector<ModelOutcome> analyse_run(db::Store& store, int64_t run_id,
                                      const AnalysisInputs& inputs, const std::string& now_iso,
                                      const std::vector<RecordedDwell>& dwells);

}  // namespace hb::analysis
