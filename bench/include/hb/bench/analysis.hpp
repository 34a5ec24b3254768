#pragma once
// What happens when a run completes: fit the recipe's model (and the ones it compares) on the
// stored samples, validate each against the run's Table-1 steps, and store both. Working from
// the store, not from memory, makes a fresh run, a resumed run and a re-analysis the same.
#include <string>
#include <vector>

#include "hb/calib/fit.hpp"
#include "hb/db/store.hpp"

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

// A completed dwell as the fits see it: its row and the statistics of its valid samples.
struct RecordedDwell {
  db::StepRecord step;
  calib::Observation observation;
};
std::vector<RecordedDwell> recorded_dwells(db::RunReader& store, int64_t run_id);

}  // namespace hb::bench
