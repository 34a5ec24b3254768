#include "hb/bench/plan_summary.hpp"

#include "hb/bench/instrument_factory.hpp"

namespace hb::bench {

nlohmann::json plan_summary(const RecipeFile& recipe, const BenchConfig& config) {
  using nlohmann::json;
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
          {"sensor",
           {{"model", plan.sensor.model},
            {"rate_hz", plan.sensor.rate_hz},
            {"format", instruments::to_string(plan.sensor.format)}}},
          {"max_field_nT", plan.max_field_nT},
          {"steps", steps},
          {"total_samples", plan.total_samples()},
          // On the bench the plan would run on: its coils' lag and its sensor's handling.
          {"lab_time_s", plan.estimated_lab_time_s(bench_timing(config))},
          {"analysis", {{"model", plan.analysis.model}, {"compare", plan.analysis.compare}}}};
}

}  // namespace hb::bench
