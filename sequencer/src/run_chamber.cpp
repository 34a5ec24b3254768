#include "run_chamber.hpp"

#include <algorithm>
#include <cmath>
#include <sstream>

namespace hb::sequencer::detail {

std::string fmt_C(double t_C) {
  std::ostringstream os;
  os.precision(1);
  // No "-0.0 °C" for a reading a hair below zero.
  os << std::fixed << (std::abs(t_C) < 0.05 ? 0.0 : t_C) << " °C";
  return os.str();
}

std::optional<std::string> chamber_range_problem(const Plan& plan, instruments::Chamber& chamber) {
  const auto range = chamber.setpoint_range_C();
  for (const auto& s : plan.steps)
    if (s.soak && !range.contains(s.soak->setpoint_C))
      return "the plateau at " + fmt_C(s.soak->setpoint_C) + " is outside the chamber's range " +
             fmt_C(range.min_C) + ".." + fmt_C(range.max_C);
  return std::nullopt;
}

const PlannedStep* plateau_to_soak_again(const Plan& plan, std::size_t first_step) {
  if (first_step == 0 || first_step >= plan.steps.size()) return nullptr;
  const PlannedStep& next = plan.steps[first_step];
  if (next.plateau < 0 || next.soak) return nullptr;
  for (std::size_t i = first_step; i-- > 0;)
    if (plan.steps[i].soak && plan.steps[i].plateau == next.plateau) return &plan.steps[i];
  return nullptr;
}

std::optional<std::string> soak_chamber(const PlannedStep& s, instruments::Chamber& chamber,
                                        instruments::Clock& clock, RunObserver& observer,
                                        const RunOptions& options, double estimate_s,
                                        const SoakHooks& hooks) {
  const Soak& k = *s.soak;
  const std::string during = "during the soak at " + fmt_C(k.setpoint_C);
  chamber.set_ramp_rate_C_per_min(k.ramp_C_per_min);
  chamber.set_setpoint_C(k.setpoint_C);
  chamber.set_running(true);
  const double start = clock.now_s();
  const double estimate = std::max(1.0, estimate_s);
  // Lab times (GCC's maybe-uninitialized misreads optionals here): < 0 for "not yet".
  double stable_since = -1.0, allowance_until = -1.0;
  instruments::ChamberReading r;
  for (;;) {
    hooks.check_stop();
    const auto st = chamber.status();
    if (st.any_alarm)
      return "chamber alarm " + during + ": " + instruments::describe_chamber_alarms(st.alarms);
    if (!st.running) return "chamber stopped " + during;
    r = chamber.read_temperature();
    const double now = clock.now_s();
    if (allowance_until < 0.0) {
      if (std::abs(r.air_C - k.setpoint_C) <= k.within_C) {
        if (stable_since < 0.0) stable_since = now;
        if (now - stable_since >= k.stable_s) allowance_until = now + k.dut_lag_s;
      } else {
        stable_since = -1.0;
      }
    }
    SoakProgress p;
    p.reading = r;
    p.setpoint_C = k.setpoint_C;
    p.stable_for_s = stable_since >= 0.0 ? now - stable_since : 0.0;
    p.phase = allowance_until >= 0.0                 ? "DUT allowance"
              : stable_since >= 0.0                  ? "stable"
              : r.working_setpoint_C != k.setpoint_C ? "ramping"
                                                     : "stabilising";
    p.fraction = std::clamp((now - start) / estimate, 0.0, 1.0);
    observer.soak_progress(s, p);
    if (hooks.progress) hooks.progress(std::min(now - start, estimate));
    if (allowance_until >= 0.0 && now >= allowance_until) break;
    if (now - start > k.max_s)
      return "the chamber did not hold " + fmt_C(k.setpoint_C) + " ± " + fmt_C(k.within_C) +
             " for " + std::to_string(static_cast<int>(k.stable_s / 60.0)) +
             " min within the soak's timeout (air at " + fmt_C(r.air_C) + ")";
    // At least four looks within the stable time, so a short one is not overshot by a poll.
    double next = std::min(options.chamber_poll_s, std::max(1.0, k.stable_s / 4.0));
    if (allowance_until >= 0.0) next = std::min(next, allowance_until - now);
    hooks.wait(std::max(0.0, next));
  }
  std::ostringstream os;
  os << "plateau " << k.plateau + 1 << "/" << k.plateaus << ": chamber at " << fmt_C(r.air_C)
     << " (setpoint " << fmt_C(k.setpoint_C) << "), stable within ± " << fmt_C(k.within_C)
     << " for " << k.stable_s / 60.0 << " min, then " << k.dut_lag_s / 60.0
     << " min for the DUT (DUT probe " << fmt_C(r.dut_C) << ") after "
     << (clock.now_s() - start) / 60.0 << " min";
  observer.event(common::EventKind::environment, os.str());
  return std::nullopt;
}

std::pair<common::EventKind, std::string> chamber_safe(instruments::Chamber& chamber,
                                                       instruments::Clock& clock,
                                                       const RunOptions& options) {
  try {
    chamber.set_setpoint_C(options.chamber_safe_C);
    const double until = clock.now_s() + kChamberSafeMax_s;
    double air = chamber.read_temperature().air_C;
    while (std::abs(air - options.chamber_safe_C) > kChamberSafeBand_C && clock.now_s() < until &&
           chamber.status().running) {
      clock.sleep_for(options.chamber_poll_s);
      air = chamber.read_temperature().air_C;
    }
    chamber.set_running(false);
    return {common::EventKind::safe_state, "chamber: setpoint " + fmt_C(options.chamber_safe_C) +
                                               ", air at " + fmt_C(air) + ", stopped"};
  } catch (const std::exception& e) {
    try {
      chamber.set_running(false);
    } catch (const instruments::InstrumentError&) {
      // Said below: a chamber that cannot be reached cannot be stopped either.
    }
    return {common::EventKind::safe_state,
            std::string("chamber: bringing it to a safe temperature failed: ") + e.what()};
  }
}

}  // namespace hb::sequencer::detail
