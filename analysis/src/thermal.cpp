#include "hb/analysis/thermal.hpp"

#include <cmath>

#include "hb/calib/uncertainty.hpp"

namespace hb::analysis {

std::optional<ThermalRun> thermal_run(const std::vector<db::StepTemperatureRecord>& temperatures) {
  if (temperatures.empty()) return std::nullopt;
  ThermalRun run;
  std::map<int, std::pair<double, int>> sums;
  for (const auto& t : temperatures) {
    run.plateau_of_step[t.idx] = t.plateau;
    run.dut_C_of_step[t.idx] = t.dut_C;
    sums[t.plateau].first += t.dut_C;
    ++sums[t.plateau].second;
  }
  for (const auto& [plateau, s] : sums) run.plateau_C[plateau] = s.first / s.second;
  return run;
}

ThermalFit fit_thermal(calib::Model model, const std::vector<calib::Observation>& observations,
                       const ThermalRun& run, const calib::FitOptions& options) {
  std::map<int, std::vector<calib::Observation>> by_plateau;
  for (const auto& o : observations)
    if (const auto it = run.plateau_of_step.find(o.step); it != run.plateau_of_step.end())
      by_plateau[it->second].push_back(o);
  calib::FitOptions type_a;
  type_a.estimator = options.estimator;
  std::vector<calib::PlateauCalibration> plateaus;
  int reference = by_plateau.begin()->first;
  for (const auto& [plateau, obs] : by_plateau) {
    const calib::FitResult r = calib::fit(model, obs, type_a);
    const auto budget = calib::parameter_budget(r.calibration.A(), r.components);
    calib::PlateauCalibration p;
    p.temperature_C = run.plateau_C.at(plateau);
    p.calibration = r.calibration;
    p.B0_u_nT = budget.u.B0_nT;
    p.B0_dof = budget.dof.B0_nT;
    p.scale_u = budget.u.A.diagonal();
    p.scale_dof = budget.dof.A.diagonal();
    plateaus.push_back(p);
    if (std::abs(p.temperature_C - calib::kDefaultTRef_C) <
        std::abs(run.plateau_C.at(reference) - calib::kDefaultTRef_C))
      reference = plateau;
  }
  ThermalFit out{calib::fit(model, by_plateau.at(reference), options), run.plateau_C.at(reference),
                 calib::fit_tempco(plateaus)};
  // The range the model holds over, outward to the tenth of a degree a chamber's display
  // shows: the plateaus' means sit a few hundredths inside their setpoints.
  out.tempco.min_C = std::floor(out.tempco.min_C * 10.0 + 1e-9) / 10.0;
  out.tempco.max_C = std::ceil(out.tempco.max_C * 10.0 - 1e-9) / 10.0;
  return out;
}

Tempco tempco_summary(const calib::TempcoFit& f) {
  Tempco t;
  t.T_ref_C = f.T_ref_C;
  t.min_C = f.min_C;
  t.max_C = f.max_C;
  t.plateaus = f.plateaus;
  t.offset_nT_per_C = f.offset_nT_per_C;
  t.scale_ppm_per_C = f.scale_ppm_per_C;
  t.offset_U_nT_per_C = f.offset_U;
  t.scale_U_ppm_per_C = f.scale_U_ppm;
  return t;
}

}  // namespace hb::analysis
