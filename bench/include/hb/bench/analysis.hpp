#pragma once
// What happens when a run completes: fit the recipe's model (and the ones it compares) on the
// stored samples, validate each against the run's Table-1 steps, and store both. Working from
// the store, not from memory, makes a fresh run, a resumed run and a re-analysis the same.
#include <string>
#include <vector>

#include "hb/bench/report.hpp"
#include "hb/bench/station.hpp"
#include "hb/calib/fit.hpp"
#include "hb/calib/noise.hpp"
#include "hb/calib/uncertainty.hpp"
#include "hb/db/store.hpp"
#include "hb/sequencer/plan.hpp"

namespace hb::bench {

struct ModelOutcome {
  std::string model;
  int64_t fit_id = 0;
  bool validated = false;  // the run had validation steps
  bool passed = false;
};

// Fits and validates `models` (the first is the primary one) on run `run_id`; adds rows.
// Throws calib::CalibError when the data cannot support a model, InputError for an unknown one.
std::vector<ModelOutcome> analyse_run(db::Store& store, int64_t run_id,
                                      const std::vector<std::string>& models,
                                      const std::string& now_iso);

// How a plan's analysis fits on a station: the recipe's estimator and the station's Type-B
// terms. A run's analysis and bench check's prediction both ask here.
calib::FitOptions fit_options(const sequencer::Analysis& analysis, const Station& station);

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

}  // namespace hb::bench
