#pragma once
// What happens when a run completes: fit the recipe's model (and the ones it compares) on the
// stored samples, validate each against the run's Table-1 steps, and store both. Working from
// the store, not from memory, makes a fresh run, a resumed run and a re-analysis the same.
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "hb/calib/calibration.hpp"
#include "hb/db/store.hpp"

namespace hb::bench {

struct ModelOutcome {
  std::string model;
  int64_t fit_id = 0;
  bool validated = false;  // the run had validation steps
  bool passed = false;
  nlohmann::json document;  // the calibration document (report --format json)
};

// Fits and validates `models` (the first is the primary one) on run `run_id`; adds rows.
// Throws calib::CalibError when the data cannot support a model.
std::vector<ModelOutcome> analyse_run(db::Store& store, int64_t run_id,
                                      const std::vector<std::string>& models,
                                      const std::string& now_iso);

// The calibration document of the latest fit of `model` (or the run's primary model when
// empty) of a run: {"format": "helmholtz-bench/calibration@1", serial, model, parameters,
// uncertainties, run, validation, ...}. Throws UsageError when there is no such fit.
nlohmann::json calibration_document(db::Store& store, int64_t run_id, const std::string& model);

// Reads a calibration document (as written by `bench report --format json`, or by hand with
// only "model" and "parameters"); throws UsageError naming the file and the key.
calib::Calibration calibration_from_document(const nlohmann::json& doc, const std::string& file,
                                             const std::string& model_override);

}  // namespace hb::bench
