#pragma once
// The analysis of a thermal run (docs/calibration.md "Temperature"): its dwells grouped by the
// chamber plateau they ran at, each plateau calibrated on its own, and the temperature model
// fitted to those calibrations.
#include <map>
#include <optional>
#include <vector>

#include "hb/analysis/document.hpp"
#include "hb/calib/fit.hpp"
#include "hb/calib/tempco.hpp"
#include "hb/db/records.hpp"

namespace hb::analysis {

struct ThermalRun {
  std::map<int, int> plateau_of_step;  // plan index → plateau
  std::map<int, double> dut_C_of_step;
  std::map<int, double> plateau_C;  // the sensor's mean temperature over each plateau's dwells
};
// None for a run without dwell temperatures (no chamber).
std::optional<ThermalRun> thermal_run(const std::vector<db::StepTemperatureRecord>& temperatures);

struct ThermalFit {
  // The plateau nearest the model's T_ref, fitted with the run's options (its station terms):
  // the document's parameters and budget are those at that temperature.
  calib::FitResult reference;
  double reference_C = 0.0;
  calib::TempcoFit tempco;
};
// Each plateau's own fit (no station terms: the same at every plateau, they move no slope),
// then the temperature model. CalibError when a plateau cannot support the model.
ThermalFit fit_thermal(calib::Model model, const std::vector<calib::Observation>& observations,
                       const ThermalRun& run, const calib::FitOptions& options);

// The document's temperature section.
Tempco tempco_summary(const calib::TempcoFit& fit);

}  // namespace hb::analysis
