#include "hb/app/plan_summary.hpp"

#include <chrono>
#include <cmath>
#include <string>
#include <vector>

#include <fmt/format.h>

#include "hb/analysis/analyse.hpp"
#include "hb/analysis/document_json.hpp"
#include "hb/app/instrument_factory.hpp"
#include "hb/calib/design.hpp"
#include "hb/calib/tempco.hpp"
#include "hb/common/dates.hpp"
#include "hb/common/errors.hpp"
#include "hb/instruments/sensor_catalog.hpp"
#include "hb/sim/sim_config.hpp"

namespace hb::app {

namespace {

using nlohmann::json;

// The simulated bench's truth, as the configuration gives it.
sim::SimConfig simulated(const Configuration& config) {
  try {
    return sim::sim_config_from_json(config.sim, config.source);
  } catch (const common::JsonError& e) {
    throw common::InputError(e.what());
  }
}

// What the prediction assumes of the sensor: the simulated sensor's own truth on a simulated
// bench; on a real one, the defaults of the simulated HMR2300 (5 nT noise, 3 nT power-up
// repeatability, A = I), the repeatability replaced by the station's figure where it gives one.
std::pair<calib::NoiseModel, std::string> noise_model(const sequencer::Plan& plan,
                                                      const Configuration& config) {
  calib::NoiseModel m;
  const auto* facts = instruments::find_sensor_model(plan.sensor.model);
  const double q = facts ? facts->nT_per_count : 0.0;
  std::string source = "assumed: a typical HMR2300 (5 nT noise, 3 nT power-up repeatability)";
  if (config.magnetometer == "sim") {
    const sim::SimConfig sim = simulated(config);
    for (int i = 0; i < 3; ++i)
      for (int j = 0; j < 3; ++j)
        m.A(i, j) = sim.sensor.A[static_cast<std::size_t>(i)][static_cast<std::size_t>(j)];
    const double counts = sim.sensor.quantize ? q : 0.0;
    m.sample_sigma_nT =
        calib::effective_sample_sigma_nT(sim.sensor.noise_nT, counts, sim.coil.noise_nT, m.A);
    m.rounding_nT = calib::dwell_rounding_nT(sim.sensor.noise_nT, counts, sim.coil.noise_nT, m.A);
    m.session_sigma_nT = sim.sensor.session_sigma_nT;
    source = "the simulated sensor's truth";
  } else {
    m.sample_sigma_nT = calib::effective_sample_sigma_nT(5.0, q, 0.5, m.A);
    m.rounding_nT = calib::dwell_rounding_nT(5.0, q, 0.5, m.A);
    if (const auto rep = config.station.uncertainty.sensor_repeatability_nT) {
      m.session_sigma_nT = *rep;
      source += "; repeatability from the station";
    }
  }
  return {m, source};
}

json model_names(const std::vector<calib::Model>& models) {
  json out = json::array();
  for (const auto m : models) out.push_back(calib::to_string(m));
  return out;
}

// A thermal plan's temperature coefficients: its first plateau's dwells predicted with no
// station terms (the same at every plateau, they move no slope), the same at every plateau.
std::optional<json> predicted_tempco(const sequencer::Plan& plan, calib::Model model,
                                     const calib::NoiseModel& noise,
                                     const calib::FitOptions& options) {
  std::vector<double> plateaus_C;
  std::vector<calib::PlannedDwell> first;
  for (const auto& s : plan.steps) {
    if (s.soak) plateaus_C.push_back(s.soak->setpoint_C);
    const auto role = sequencer::calib_role(s.role);
    if (s.plateau == 0 && s.kind == sequencer::StepKind::dwell && role)
      first.push_back({*role, calib::to_vec3(s.field_nT), s.samples, s.session, s.power_session});
  }
  if (plateaus_C.size() < 2) return std::nullopt;
  calib::FitOptions type_a;
  type_a.estimator = options.estimator;
  try {
    const calib::Prediction p = calib::predict(model, first, noise, type_a);
    calib::PlateauCalibration typical;
    typical.calibration =
        calib::Calibration(model, calib::Vec3::Zero(), calib::Vec3::Zero(), noise.A);
    typical.B0_u_nT = p.budget.u.B0_nT;
    typical.B0_dof = p.budget.dof.B0_nT;
    typical.scale_u = p.budget.u.A.diagonal();
    typical.scale_dof = p.budget.dof.A.diagonal();
    const auto t = calib::predict_tempco(plateaus_C, typical);
    return json{{"plateaus_C", plateaus_C},
                {"expanded_uncertainties",
                 {{"offset_nT_per_C", analysis::stored::vec_json(t.offset_U_nT_per_C)},
                  {"scale_ppm_per_C", analysis::stored::vec_json(t.scale_U_ppm_per_C)}}}};
  } catch (const calib::CalibError& e) {
    return json{{"error", e.what()}};
  }
}

json predicted(const sequencer::Plan& plan, const Configuration& config) {
  const calib::Model model = plan.analysis.model;
  const std::string model_name = calib::to_string(model);
  std::vector<calib::PlannedDwell> dwells;
  for (const auto& s : plan.steps) {
    const auto role = sequencer::calib_role(s.role);
    if (s.kind != sequencer::StepKind::dwell || !role) continue;
    dwells.push_back({*role, calib::to_vec3(s.field_nT), s.samples, s.session, s.power_session});
  }
  const auto [noise, source] = noise_model(plan, config);
  // A run started today would take the reference's age as of today.
  analysis::UncertaintyTerms terms = config.station.uncertainty;
  const auto today = std::chrono::floor<std::chrono::days>(std::chrono::system_clock::now());
  terms.reference_age_years =
      analysis::reference_age_years(config.station, common::iso_date(today));
  const calib::FitOptions options = analysis::fit_options(plan.analysis.estimator, terms);
  calib::Prediction p;
  try {
    p = calib::predict(model, dwells, noise, options);
  } catch (const calib::CalibError& e) {
    // The recipe check lets through only plans the model can fit, so this is a plan the
    // prediction's own fits refuse: say so in the summary rather than fail the check.
    return {{"model", model_name}, {"error", e.what()}};
  }
  auto figures = [](const calib::ParameterFigureSet& f, const calib::Decomposition& d) {
    return analysis::stored::figures_json(analysis::parameter_figures(f, d));
  };
  json out = {{"model", model_name},
              {"estimator", calib::to_string(plan.analysis.estimator)},
              {"uncertainties", figures(p.budget.u, p.budget.decomposition.u)},
              {"expanded_uncertainties", figures(p.budget.U, p.budget.decomposition.U)},
              {"assumptions",
               {{"sample_sigma_nT", analysis::stored::vec_json(noise.sample_sigma_nT)},
                {"session_sigma_nT", noise.session_sigma_nT},
                {"source", source}}}};
  out["validation_rms_nT"] = p.validated ? analysis::stored::vec_json(p.validation_rms_nT) : json();
  out["floor_rms_nT"] = p.validated ? analysis::stored::vec_json(p.floor_rms_nT) : json();
  if (const auto t = predicted_tempco(plan, model, noise, options)) out["tempco"] = *t;
  return out;
}

}  // namespace

std::vector<std::string> plan_warnings(const sequencer::Plan& plan, const Configuration& config) {
  std::vector<std::string> out;
  const auto* facts = instruments::find_sensor_model(plan.sensor.model);
  if (facts == nullptr) return out;
  calib::Vec3 B0 = calib::Vec3::Zero();
  calib::Mat3 A = calib::Mat3::Identity(), b = calib::Mat3::Zero();
  double spread = 0.0;
  if (config.magnetometer == "sim") {
    const sim::SimConfig sim = simulated(config);
    for (std::size_t i = 0; i < 3; ++i) {
      B0(static_cast<int>(i)) = sim.sensor.B0_nT[i];
      for (std::size_t j = 0; j < 3; ++j) {
        A(static_cast<int>(i), static_cast<int>(j)) = sim.sensor.A[i][j];
        b(static_cast<int>(i), static_cast<int>(j)) = sim.sensor.b_ij_nT[i][j];
      }
    }
    spread = 4.0 * std::hypot(sim.sensor.noise_nT, sim.sensor.session_sigma_nT);
  }
  const double limit = 0.9 * facts->full_scale_nT();
  std::string last_source;
  for (const auto& s : plan.steps) {
    if (s.kind != sequencer::StepKind::dwell || s.source == last_source) continue;
    const calib::Vec3 B = calib::to_vec3(s.field_nT);
    calib::Vec3 W = B0 + A * B;
    for (int j = 0; j < 3; ++j)
      if (B(j) != 0.0) W += b.col(j);
    int axis = 0;
    const double peak = W.cwiseAbs().maxCoeff(&axis) + spread;
    if (peak < limit) continue;
    last_source = s.source;
    out.push_back(fmt::format(
        "{} ({}): the sensor would read up to {:.0f} nT on {}, within 10 % of the {}'s full scale "
        "of ±{:.0f} nT; its readings may clip, and a clipped dwell cannot be used",
        s.source, s.label, peak, calib::axis_name(axis), plan.sensor.model,
        facts->full_scale_nT()));
  }
  return out;
}

std::optional<std::string> settling_shortfall(const sequencer::Plan& plan,
                                              const Configuration& config) {
  const sequencer::InstrumentTiming timing = instrument_timing(config);
  const double tau = timing.coil_tau_s;
  if (!(tau > 0.0)) return std::nullopt;
  const sequencer::LabTimeEstimate estimate = sequencer::estimate_lab_time(plan, timing);
  const calib::NoiseModel noise = noise_model(plan, config).first;
  calib::Vec3 before = calib::Vec3::Zero();
  for (const auto& s : plan.steps) {
    if (s.kind == sequencer::StepKind::power_cycle) before = calib::Vec3::Zero();
    if (s.kind != sequencer::StepKind::dwell) continue;
    const calib::Vec3 field = calib::to_vec3(s.field_nT);
    const calib::Vec3 jump = (field - before).cwiseAbs();
    before = field;
    const auto role = sequencer::calib_role(s.role);
    if (!role || (*role != calib::Role::fit && *role != calib::Role::zero_field)) continue;
    // The lag's error e(t) = Δ·e^(−t/τ), averaged over the dwell [t_s, t_s + T].
    const double settle = estimate.settle_s[s.index];
    const double T = static_cast<double>(s.samples) / plan.sensor.rate_hz;
    const double share = tau / T * (1.0 - std::exp(-T / tau));
    const calib::Vec3 sigma = calib::dwell_mean_variance(noise, s.samples).cwiseSqrt();
    int axis = 0;
    const calib::Vec3 tail = jump * share * std::exp(-settle / tau);
    if ((tail.array() <= sigma.array()).all()) continue;
    (tail.array() - sigma.array()).maxCoeff(&axis);
    const double needed =
        sigma(axis) > 0.0 ? tau * std::log(jump(axis) * share / sigma(axis)) : HUGE_VAL;
    return fmt::format(
        "{} ({}): the coils' lag (τ = {:g} s) leaves {:.2g} nT of the {:.0f} nT step on {} in the "
        "dwell's mean after {:.1f} s of settling, more than the dwell's predicted uncertainty "
        "{:.2g} nT; {}",
        s.source, s.label, tau, tail(axis), jump(axis), calib::axis_name(axis), settle, sigma(axis),
        std::isfinite(needed) ? fmt::format("give it a settle_s of at least {:.1f} s",
                                            std::ceil(needed * 10.0) / 10.0)
                              : std::string("a sensor without noise or rounding sees any tail"));
  }
  return std::nullopt;
}

nlohmann::json plan_summary(const RecipeFile& recipe, const Configuration& config) {
  const sequencer::Plan& plan = recipe.plan;
  json steps = json::array();
  for (const auto& s : plan.steps) {
    json step = {{"index", s.index},
                 {"kind", sequencer::to_string(s.kind)},
                 {"role", sequencer::to_string(s.role)},
                 {"label", s.label},
                 {"source", s.source}};
    switch (s.kind) {
      case sequencer::StepKind::dwell:
        step["field_nT"] = json::array({s.field_nT[0], s.field_nT[1], s.field_nT[2]});
        step["settle_s"] = s.settle_s;
        step["samples"] = s.samples;
        step["field_tolerance_nT"] = s.field_tolerance_nT;
        if (s.session >= 0) step["session"] = s.session;
        step["power_session"] = s.power_session;
        if (s.role == sequencer::StepRole::validation)
          step["limit_per_axis_nT"] = s.limit_per_axis_nT;
        break;
      case sequencer::StepKind::power_cycle:
        step["off_s"] = s.off_s;
        step["on_s"] = s.on_s;
        break;
      case sequencer::StepKind::prompt:
        step["message"] = s.message;
        break;
      case sequencer::StepKind::wait:
        step["seconds"] = s.wait_s;
        break;
    }
    steps.push_back(step);
  }
  return {{"recipe", plan.recipe_name},
          {"file", recipe.path},
          {"description", plan.description},
          {"purpose", plan.purpose},
          {"sensor",
           {{"model", plan.sensor.model},
            {"rate_hz", plan.sensor.rate_hz},
            {"format", instruments::to_string(plan.sensor.format)}}},
          {"max_field_nT", plan.max_field_nT},
          {"steps", steps},
          {"total_samples", plan.total_samples()},
          // On the bench the plan would run on: its coils' lag and its sensor's handling.
          {"lab_time_s", plan.estimated_lab_time_s(instrument_timing(config))},
          {"analysis",
           {{"model", calib::to_string(plan.analysis.model)},
            {"compare", model_names(plan.analysis.compare)},
            {"estimator", calib::to_string(plan.analysis.estimator)}}},
          {"predicted", predicted(plan, config)},
          {"warnings", plan_warnings(plan, config)}};
}

}  // namespace hb::app
