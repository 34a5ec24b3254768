#include "hb/sequencer/run.hpp"

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdint>
#include <sstream>
#include <stdexcept>
#include <utility>

#include "hb/instruments/sensor_catalog.hpp"
#include "run_chamber.hpp"

namespace hb::sequencer {

namespace {

using instruments::InstrumentError;
using instruments::MagSample;

// The run ends early for a reason that is not an instrument failure.
struct Stop {
  RunOutcome outcome;
  std::string reason;
};

std::string fmt_vec(const Vec3& v) {
  std::ostringstream os;
  os.precision(1);
  os << std::fixed << "(" << v[0] << ", " << v[1] << ", " << v[2] << ") nT";
  return os.str();
}

// "Mount the sensor (answered by Alice at 2024-05-01T10:00:00.000Z: done)": the run log
// keeps who confirmed a prompt, when, and what they said.
std::string answered_text(const std::string& message, const PromptAnswer& a) {
  std::string text = message + " (answered by " + (a.by.empty() ? "an unnamed operator" : a.by);
  if (!a.at.empty()) text += " at " + a.at;
  if (!a.answer.empty()) text += ": " + a.answer;
  return text + ")";
}

// How many times a prompt that records a value asks again for an answer it cannot read.
constexpr int kRecordAttempts = 3;

}  // namespace

std::optional<double> parse_temperature_C(const std::string& answer) {
  std::string t = answer;
  std::replace(t.begin(), t.end(), ',', '.');
  const char* begin = t.c_str();
  char* end = nullptr;
  const double v = std::strtod(begin, &end);
  if (end == begin || !std::isfinite(v)) return std::nullopt;
  std::string unit(end);
  unit.erase(std::remove(unit.begin(), unit.end(), ' '), unit.end());
  if (!unit.empty() && unit != "C" && unit != "°C" && unit != "degC") return std::nullopt;
  if (v < -40.0 || v > 85.0) return std::nullopt;
  return v;
}

std::string ambient_temperature_event(double celsius, const PromptAnswer& a) {
  std::ostringstream os;
  os << "ambient temperature " << celsius << " °C (answered by "
     << (a.by.empty() ? std::string("an unnamed operator") : a.by);
  if (!a.at.empty()) os << " at " << a.at;
  os << ")";
  return os.str();
}

namespace {

class Runner {
 public:
  Runner(const Plan& plan, const Instruments& bench, RunObserver& obs, const RunOptions& opt)
      : plan_(plan),
        bench_(bench),
        obs_(obs),
        opt_(opt),
        estimate_(estimate_lab_time(plan, opt.timing)) {
    // The ETA counts down the same estimate `bench check` prints: the start, every step and
    // the safe end; a resumed run has done the steps before its resume point.
    total_s_ = estimate_.total_s();
    done_s_ = estimate_.start_s;
    if (const auto* facts = instruments::find_sensor_model(plan_.sensor.model))
      nT_per_count_ = facts->nT_per_count;
    for (std::size_t i = 0; i < opt_.first_step && i < plan_.steps.size(); ++i)
      done_s_ += estimate_.steps_s[i];
  }

  RunResult run() {
    RunResult result;
    const PlannedStep* current = nullptr;
    try {
      check_stop();  // a stop before anything moved
      prepare();
      resoak_if_resumed_inside_a_plateau();
      for (std::size_t i = opt_.first_step; i < plan_.steps.size(); ++i) {
        current = &plan_.steps[i];
        check_stop();
        report_progress(*current);
        execute(*current);
        current = nullptr;
        done_s_ += estimate_.steps_s[i];
        ++result.steps_completed;
      }
    } catch (const Stop& stop) {
      result.outcome = stop.outcome;
      result.reason = stop.reason;
    } catch (const InstrumentError& e) {
      result.outcome = RunOutcome::failed;
      result.reason = e.what();
    } catch (const std::exception& e) {
      // Not an instrument's documented failure (a store error from the observer, a bug in a
      // driver): the hardware is made safe all the same, and the cause is kept.
      result.outcome = RunOutcome::failed;
      result.reason = std::string("unexpected error: ") + e.what();
    }
    result.retries = retries_;
    // Safety before bookkeeping: the observer may be what failed.
    const auto safe = safe_state();
    // A run whose end could not be made safe is not a success, whatever it measured.
    if (!safe.confirmed) {
      static const std::string kUnsafe =
          "the bench could not be confirmed safe (setpoint zero, output off)";
      result.reason = result.outcome == RunOutcome::completed ? kUnsafe + " after the run"
                                                              : result.reason + "; " + kUnsafe;
      result.outcome = RunOutcome::failed;
    }
    const auto& safe_notes = safe.notes;
    if (result.outcome != RunOutcome::completed) {
      notify(result, [&] {
        if (current) obs_.step_failed(*current, result.reason);
      });
      notify(result, [&] { obs_.event(event_kind(result.outcome), result.reason); });
    }
    // Bad frames are counted by the driver, not returned: the run log keeps the tally so a
    // run that recovered from them says so.
    notify(result, [&] { obs_.event(common::EventKind::sensor_link, sensor_link_text()); });
    for (const auto& [kind, message] : safe_notes)
      notify(result, [&] { obs_.event(kind, message); });
    if (result.outcome == RunOutcome::completed) {
      Progress p;
      p.step_index = plan_.steps.size();
      p.step_count = plan_.steps.size();
      p.label = "done";
      p.fraction = 1.0;
      notify(result, [&] { obs_.progress(p); });
    }
    return result;
  }

 private:
  void prepare() {
    const double limit = bench_.coil.field_limit_nT();
    const double needed = max_commanded_nT(plan_);
    if (needed > limit)
      throw Stop{RunOutcome::failed, "the recipe commands " + std::to_string(needed) +
                                         " nT but the coil controller allows " +
                                         std::to_string(limit) + " nT per axis"};
    const bool needs_power = std::any_of(plan_.steps.begin(), plan_.steps.end(),
                                         [](auto& s) { return s.kind == StepKind::power_cycle; });
    if (needs_power && bench_.power == nullptr)
      throw Stop{RunOutcome::failed,
                 "the recipe power-cycles the sensor but no DUT power switch is configured"};
    if (std::any_of(plan_.steps.begin(), plan_.steps.end(), [](auto& s) { return s.soak; }))
      check_chamber_range();
    auto status = read_status();
    if (status.faults == static_cast<std::uint16_t>(instruments::CoilFault::watchdog)) {
      // A tripped watchdog alone is what a host that died mid-run leaves behind, by design
      // (the controller went to zero with its output off): clearing it is part of taking the
      // bench over, and is logged. Any other latched fault stops the run.
      bench_.coil.reset_faults();
      obs_.event(common::EventKind::fault_reset,
                 "cleared a watchdog fault left by an earlier host session");
      status = read_status();
    }
    if (status.any_fault)
      throw Stop{RunOutcome::failed, "coil controller reports latched faults: " +
                                         instruments::describe_faults(status.faults)};
    bench_.coil.arm_watchdog(opt_.watchdog);
    armed_ = true;
    bench_.coil.set_field({0.0, 0.0, 0.0});
    bench_.coil.set_output(true);
    if (bench_.power && !bench_.power->power()) {
      bench_.power->set_power(true);
      bench_.clock.sleep_for(1.0);
      bench_.magnetometer.power_cycled();
      // A power-up redraws the sensor's offset, as a power cycle does: the log says so.
      obs_.event(common::EventKind::power_cycle,
                 "the DUT power was off: switched on before the first step");
    }
    configure_sensor();
  }

  void configure_sensor() {
    instruments::MagnetometerSettings settings;
    settings.rate_hz = plan_.sensor.rate_hz;
    settings.format = plan_.sensor.format;
    bench_.magnetometer.configure(settings);
    bench_.magnetometer.start_stream();
  }

  void check_stop() const {
    if (opt_.stop_requested && opt_.stop_requested->load())
      throw Stop{RunOutcome::aborted,
                 opt_.stop_reason ? opt_.stop_reason() : "stopped by the operator (signal)"};
  }

  // `step_done_s`: the estimated lab time of `s` already spent (its readings so far).
  void report_progress(const PlannedStep& s, double step_done_s = 0.0) {
    const double done = done_s_ + step_done_s;
    Progress p;
    p.step_index = s.index;
    p.step_count = plan_.steps.size();
    p.label = s.label;
    p.fraction = total_s_ > 0 ? std::clamp(done / total_s_, 0.0, 1.0) : 0.0;
    p.eta_s = std::max(0.0, total_s_ - done);
    obs_.progress(p);
  }

  // The controller's status; every read also checks that its server heartbeat still advances
  // (RunOptions::heartbeat_min_interval_s), since a stopped controller may leave every other
  // register as it was.
  instruments::CoilStatus read_status() {
    const auto status = bench_.coil.status();
    const double now = bench_.clock.now_s();
    last_status_s_ = now;
    if (!heartbeat_ || heartbeat_->value != status.server_heartbeat) {
      heartbeat_ = HeartbeatSeen{status.server_heartbeat, now};
    } else if (now - heartbeat_->since_s >= opt_.heartbeat_min_interval_s) {
      std::ostringstream os;
      os.precision(1);
      os << std::fixed << "coil controller stopped (server heartbeat frozen at "
         << status.server_heartbeat << " for " << now - heartbeat_->since_s << " s)";
      throw Stop{RunOutcome::failed, os.str()};
    }
    return status;
  }

  // While the field is held (after prepare): the controller must be alive, fault-free and
  // driving its output. `during` says what the run was doing ("during the dwell at ...").
  void check_coil(const std::string& during) {
    const auto status = read_status();
    // A zero-field dwell keeps its readback near zero even when the output dropped: the
    // controller's own status says whether the field was held.
    if (status.any_fault || !status.output_on)
      throw Stop{RunOutcome::failed,
                 std::string(status.output_on ? "coil controller reported a fault"
                                              : "coil controller dropped its output") +
                     " " + during + coil_trouble(status)};
  }

  // Sleeps on the run's clock in slices, so a stop request is seen within ~0.2 s and, with
  // `during`, the controller is checked at least every status_period_s.
  void wait_for(double dt_s, const std::string& during = "") {
    const double until = bench_.clock.now_s() + dt_s;
    while (bench_.clock.now_s() < until) {
      check_stop();
      if (!during.empty() && bench_.clock.now_s() - last_status_s_ >= opt_.status_period_s)
        check_coil(during);
      bench_.clock.sleep_until(std::min(until, bench_.clock.now_s() + 0.2));
    }
  }

  // Counts a valid reading of a dwell at `setpoint_nT` into the identical-readings streak
  // (RunOptions says why the rule and its threshold); invalid readings neither extend nor
  // break it. Only readings after a setpoint change of several counts since the streak began
  // count towards it.
  void watch_stuck(const MagSample& m, const Vec3& setpoint_nT) {
    if (!m.valid) return;
    if (!last_raw_ || *last_raw_ != m.raw) {
      last_raw_ = m.raw;
      streak_setpoint_nT_ = setpoint_nT;
      identical_ = 0;
      return;
    }
    double change = 0.0;
    for (int i = 0; i < 3; ++i)
      change = std::max(change, std::abs(setpoint_nT[i] - streak_setpoint_nT_[i]));
    if (change >= opt_.min_field_change_counts * nT_per_count_) {
      ++identical_;
      change_nT_ = change;
    }
  }
  bool stuck() const { return identical_ >= opt_.max_identical_readings; }
  std::string stuck_text() const {
    std::ostringstream os;
    os.precision(0);
    os << std::fixed << "sensor stuck: raw counts (" << (*last_raw_)[0] << ", " << (*last_raw_)[1]
       << ", " << (*last_raw_)[2] << ") repeated by " << identical_
       << " readings in a row after the field changed by " << change_nT_ << " nT (from "
       << fmt_vec(streak_setpoint_nT_) << ")";
    return os.str();
  }

  std::string sensor_link_text() const {
    const auto c = bench_.magnetometer.counters();
    return std::to_string(c.frames) + " frames, " + std::to_string(c.bad_frames) + " bad frames, " +
           std::to_string(c.resyncs) + " resyncs";
  }

  void execute(const PlannedStep& s) {
    switch (s.kind) {
      case StepKind::dwell:
        return dwell(s);
      case StepKind::power_cycle:
        return power_cycle(s);
      case StepKind::wait:
        if (s.soak) return soak(s, true);
        obs_.step_started(s, std::nullopt);
        wait_for(s.wait_s, "during the wait of step " + std::to_string(s.index));
        obs_.step_completed(s, std::nullopt);
        return;
      case StepKind::prompt: {
        obs_.step_started(s, std::nullopt);
        if (opt_.assume_yes) {
          obs_.event(common::EventKind::prompt, s.message + " (answered by --yes)");
          if (s.record == kAmbientTemperature)
            obs_.event(common::EventKind::warning,
                       "the ambient temperature was not recorded: --yes answers "
                       "no value");
        } else {
          const bool records = s.record == kAmbientTemperature;
          const std::string question =
              records ? s.message + " [answer: the ambient temperature in °C]" : s.message;
          PromptAnswer a = opt_.ask ? opt_.ask(question) : PromptAnswer{};
          // A stop asked for while the prompt waited (Abort, a signal) is that stop, not a
          // declined prompt.
          check_stop();
          std::optional<double> celsius;
          for (int attempt = 1; records && a.proceed; ++attempt) {
            celsius = parse_temperature_C(a.answer);
            if (celsius || attempt == kRecordAttempts) break;
            obs_.event(common::EventKind::warning,
                       "'" + a.answer + "' is not a temperature in °C; asked again");
            a = opt_.ask(question);
            check_stop();
          }
          if (!a.proceed)
            throw Stop{RunOutcome::aborted,
                       "the operator declined: " + s.message +
                           (a.by.empty() ? std::string() : " (declined by " + a.by + ")")};
          obs_.event(common::EventKind::prompt, answered_text(s.message, a));
          if (celsius) {
            obs_.environment(*celsius, ambient_temperature_event(*celsius, a));
          } else if (records) {
            // The run goes on: the certificate then says the temperature was not recorded.
            obs_.event(common::EventKind::warning, "the ambient temperature was not recorded: '" +
                                                       a.answer + "' is not a temperature in °C");
          }
        }
        obs_.step_completed(s, std::nullopt);
        return;
      }
    }
  }

  bool within(const Vec3& readback, const Vec3& target, double tol) const {
    for (int i = 0; i < 3; ++i)
      if (std::abs(readback[i] - target[i]) > tol) return false;
    return true;
  }

  void dwell(const PlannedStep& s) {
    const std::string during = "during the dwell at " + fmt_vec(s.field_nT);
    bench_.coil.set_field(s.field_nT);
    wait_for(s.settle_s, during);
    // The host checks the readback itself (spec: "settled" is advisory), granting a bounded
    // extra settle for a large jump before it gives up.
    Vec3 readback = bench_.coil.read_field();
    const double give_up = bench_.clock.now_s() + opt_.max_extra_settle_s;
    while (!within(readback, s.field_nT, s.field_tolerance_nT)) {
      if (bench_.clock.now_s() >= give_up)
        throw Stop{RunOutcome::failed, "coil readback " + fmt_vec(readback) + " not within " +
                                           std::to_string(s.field_tolerance_nT) + " nT of " +
                                           fmt_vec(s.field_nT) + " after settling" +
                                           coil_trouble()};
      wait_for(kReadbackPoll_s, during);
      readback = bench_.coil.read_field();
    }
    obs_.step_started(s, readback);
    std::optional<instruments::ChamberReading> temperature_start;
    if (bench_.chamber && s.plateau >= 0) temperature_start = bench_.chamber->read_temperature();

    // Readings that arrived while the field settled belong to no step.
    const double t_start = bench_.clock.now_s();
    std::size_t valid = 0;
    std::size_t invalid_streak = 0;
    std::size_t step_retries = 0;
    const auto chunk = static_cast<std::size_t>(std::max(1.0, plan_.sensor.rate_hz));
    while (valid < s.samples) {
      check_stop();
      auto batch = read_with_retry(s, std::min(chunk, s.samples - valid), step_retries);
      std::vector<MagSample> kept;
      kept.reserve(batch.size());
      for (const auto& m : batch) {
        if (m.t_s < t_start) continue;
        if (valid == s.samples) break;
        if (m.valid) {
          ++valid;
          invalid_streak = 0;
        } else if (++invalid_streak > opt_.max_invalid_streak) {
          kept.push_back(m);  // the reading that ended the streak is evidence too
          obs_.samples(s, kept);
          throw Stop{RunOutcome::failed,
                     std::to_string(invalid_streak) + " invalid readings in a row from the sensor"};
        }
        kept.push_back(m);
        watch_stuck(m, s.field_nT);
        if (stuck()) {
          obs_.samples(s, kept);  // the streak is kept as evidence
          throw Stop{RunOutcome::failed, stuck_text()};
        }
      }
      if (!kept.empty()) obs_.samples(s, kept);
      // Once per batch (about a second of readings): a long dwell shows progress, and a
      // controller that stopped or dropped its output is noticed within the batch.
      report_progress(
          s, estimate_.settle_s[s.index] + static_cast<double>(valid) / plan_.sensor.rate_hz);
      check_coil(during);
    }
    const auto readback_end = bench_.coil.read_field();
    if (!within(readback_end, s.field_nT, s.field_tolerance_nT))
      throw Stop{RunOutcome::failed, "coil readback drifted to " + fmt_vec(readback_end) + " " +
                                         during + coil_trouble()};
    if (temperature_start) {
      const auto end = bench_.chamber->read_temperature();
      obs_.dwell_temperature(s, 0.5 * (temperature_start->air_C + end.air_C),
                             0.5 * (temperature_start->dut_C + end.dut_C));
    }
    obs_.step_completed(s, readback_end);
  }

  void check_chamber_range() {
    if (bench_.chamber == nullptr)
      throw Stop{RunOutcome::failed,
                 "the recipe holds temperature plateaus but no chamber is configured"};
    if (const auto problem = detail::chamber_range_problem(plan_, *bench_.chamber))
      throw Stop{RunOutcome::failed, *problem};
    chamber_used_ = true;
  }

  // A run resumed at a step inside a plateau finds the chamber wherever the interruption left
  // it: the plateau is soaked again (not recorded as a step) before its steps go on.
  void resoak_if_resumed_inside_a_plateau() {
    if (const PlannedStep* s = detail::plateau_to_soak_again(plan_, opt_.first_step)) {
      obs_.event(common::EventKind::warning,
                 "resumed inside plateau " + std::to_string(s->plateau + 1) +
                     ": the chamber is soaked at " + detail::fmt_C(s->soak->setpoint_C) +
                     " again before step " + std::to_string(opt_.first_step));
      soak(*s, false);
    }
  }

  // The coils wait at zero field while the chamber soaks (detail::soak_chamber).
  void soak(const PlannedStep& s, bool record) {
    if (record) obs_.step_started(s, std::nullopt);
    bench_.coil.set_field({0.0, 0.0, 0.0});
    const std::string during = "during the soak at " + detail::fmt_C(s.soak->setpoint_C);
    detail::SoakHooks hooks;
    hooks.check_stop = [this] { check_stop(); };
    hooks.wait = [this, &during](double dt_s) { wait_for(dt_s, during); };
    if (record) hooks.progress = [this, &s](double done_s) { report_progress(s, done_s); };
    const auto failure = detail::soak_chamber(s, *bench_.chamber, bench_.clock, obs_, opt_,
                                              estimate_.steps_s[s.index], hooks);
    if (failure) throw Stop{RunOutcome::failed, *failure};
    if (record) obs_.step_completed(s, std::nullopt);
  }

  // "; latched faults: watchdog" when the controller reports any; empty otherwise (or when
  // the status cannot be read, which the failure being reported already explains).
  std::string coil_trouble(std::optional<instruments::CoilStatus> status = std::nullopt) {
    try {
      if (!status) status = bench_.coil.status();
    } catch (const InstrumentError&) {
      return "";
    }
    if (!status->any_fault) return "";
    return "; latched faults: " + instruments::describe_faults(status->faults);
  }

  // "; the DUT power relay is off" when the switch says so (a pulled or tripped supply
  // explains a silent sensor); empty otherwise, or when the switch cannot be read.
  std::string dut_power_trouble() {
    if (bench_.power == nullptr) return "";
    try {
      if (!bench_.power->power()) return "; the DUT power relay is off";
    } catch (const InstrumentError&) {
      return "";
    }
    return "";
  }

  std::vector<MagSample> read_with_retry(const PlannedStep& s, std::size_t n,
                                         std::size_t& step_retries) {
    try {
      return bench_.magnetometer.read(n, opt_.read_timeout_s);
    } catch (const InstrumentError& first) {
      if (step_retries >= opt_.max_read_retries_per_step || retries_ >= opt_.max_read_retries)
        throw;
      ++step_retries;
      ++retries_;
      obs_.event(common::EventKind::retry, "step " + std::to_string(s.index) + ": " + first.what() +
                                               "; restarting the sensor stream (retry " +
                                               std::to_string(retries_) + " of at most " +
                                               std::to_string(opt_.max_read_retries) + ")");
      try {
        configure_sensor();
        return bench_.magnetometer.read(n, opt_.read_timeout_s);
      } catch (const InstrumentError& again) {
        throw InstrumentError(first.instrument(), first.operation(),
                              first.detail() + "; after restarting the stream: " + again.what() +
                                  dut_power_trouble());
      }
    }
  }

  void power_cycle(const PlannedStep& s) {
    const std::string during = "during the power cycle of step " + std::to_string(s.index);
    obs_.step_started(s, std::nullopt);
    bench_.magnetometer.stop_stream();
    bench_.power->set_power(false);
    // A sensor that restarts is new evidence: its readings start a new identical streak.
    last_raw_.reset();
    identical_ = 0;
    wait_for(s.off_s, during);
    bench_.power->set_power(true);
    wait_for(s.on_s, during);
    // The sensor restarts from its EEPROM settings: configure it again (spec: hmr2300-serial).
    // Its first readings are invalid; they arrive before the next dwell starts and are dropped.
    bench_.magnetometer.power_cycled();
    configure_sensor();
    // The run log shows each power-up of the sensor: its offset is redrawn at every one, which
    // is what the zero-field sessions and the session-referenced intercepts account for.
    std::ostringstream os;
    os << "step " << s.index << ": DUT power off for " << s.off_s << " s, on for " << s.on_s
       << " s, the sensor configured again (power session " << s.power_session << ")";
    obs_.event(common::EventKind::power_cycle, os.str());
    obs_.step_completed(s, std::nullopt);
  }

  // Tells the observer about the end; if that fails the run cannot be `completed` any more
  // (what was stored is in doubt), and the reason says why.
  template <typename F>
  void notify(RunResult& result, F&& call) {
    try {
      call();
    } catch (const std::exception& e) {
      if (result.outcome == RunOutcome::completed) result.outcome = RunOutcome::failed;
      result.reason += std::string(result.reason.empty() ? "" : "; ") +
                       "recording the end of the run failed: " + e.what();
    }
  }

  // Every path ends here: zero field, output off, watchdog disarmed. Each action is tried on
  // its own so one failing instrument does not keep the others from being made safe, and a
  // coil action up to kSafeAttempts times (a burst of refusals or a reconnect must not leave
  // the coil driven). Returns the events to record (kind, message), the last one the state
  // the controller reports.
  struct SafeState {
    std::vector<std::pair<common::EventKind, std::string>> notes;
    bool confirmed = false;  // setpoint zero and output off, as commanded and as read back
  };

  SafeState safe_state() {
    static constexpr int kSafeAttempts = 3;
    SafeState result;
    auto& notes = result.notes;
    auto attempt = [&](const char* what, int attempts, auto&& action) {
      for (int i = 1;; ++i) {
        try {
          action();
          return true;
        } catch (const std::exception& e) {
          if (i == attempts) {
            notes.emplace_back(
                common::EventKind::safe_state,
                std::string(what) + " failed" +
                    (attempts > 1 ? " " + std::to_string(attempts) + " times" : std::string()) +
                    ": " + e.what());
            return false;
          }
        }
        bench_.clock.sleep_for(0.2);
      }
    };
    std::optional<Vec3> ramped;
    bool zeroed = false;
    attempt("zero field", kSafeAttempts, [&] {
      bench_.coil.set_field({0.0, 0.0, 0.0});
      zeroed = true;
      // Let the controller ramp down before the output drops (bounded): dropping the output
      // of a coil at full current is what the ramp avoids.
      const double until = bench_.clock.now_s() + kSafeRampMax_s;
      ramped = bench_.coil.read_field();
      while (bench_.clock.now_s() < until &&
             !within(*ramped, {0.0, 0.0, 0.0}, kSafeFieldTolerance_nT)) {
        bench_.clock.sleep_for(kReadbackPoll_s);
        ramped = bench_.coil.read_field();
      }
    });
    const bool output_off =
        attempt("disable output", kSafeAttempts, [&] { bench_.coil.set_output(false); });
    // The watchdog is the controller's own way to safety: it is disarmed only once the output
    // is off, so a controller this host cannot command drops its output when the feeding stops.
    if (armed_ && output_off)
      attempt("disarm watchdog", kSafeAttempts, [&] { bench_.coil.disarm_watchdog(); });
    else if (armed_)
      notes.emplace_back(common::EventKind::safe_state,
                         "watchdog left armed: the controller drops its output once this host "
                         "stops feeding it");
    // The sensor last: a dead serial link can take a second to time out, the coils first.
    attempt("stop sensor stream", 1, [&] { bench_.magnetometer.stop_stream(); });
    // The chamber after the coils and the sensor: its return to the room takes lab time.
    if (chamber_used_) notes.push_back(detail::chamber_safe(*bench_.chamber, bench_.clock, opt_));
    bool output_reads_off = false;
    attempt("read the final state", 1, [&] {
      const auto status = bench_.coil.status();
      output_reads_off = !status.output_on;
      std::string state =
          std::string(zeroed ? "setpoint zero" : "setpoint NOT zeroed") +
          (ramped ? ", field " + fmt_vec(*ramped) + " before the output dropped" : "") +
          ", output " + (status.output_on ? "ON" : "off");
      if (status.any_fault)
        state += ", latched faults: " + instruments::describe_faults(status.faults);
      notes.emplace_back(common::EventKind::safe_state, state);
    });
    result.confirmed = zeroed && output_off && output_reads_off;
    return result;
  }

  const Plan& plan_;
  Instruments bench_;
  RunObserver& obs_;
  RunOptions opt_;
  LabTimeEstimate estimate_;
  double total_s_ = 0.0;
  double done_s_ = 0.0;
  bool armed_ = false;
  bool chamber_used_ = false;  // the chamber was commanded: the end brings it back and stops it
  std::size_t retries_ = 0;
  struct HeartbeatSeen {
    std::uint16_t value;
    double since_s;  // the first status read that showed it
  };
  std::optional<HeartbeatSeen> heartbeat_;
  double last_status_s_ = 0.0;
  // The current identical streak: its counts, the setpoint of its first reading, how many of
  // its readings came after a large enough change, and the largest such change.
  std::optional<std::array<std::int32_t, 3>> last_raw_;
  Vec3 streak_setpoint_nT_{};
  std::size_t identical_ = 0;
  double change_nT_ = 0.0;
  // The sensor's count, from its catalog entry (the recipe's sensor model is a known one).
  double nT_per_count_ = 1.0;
};

}  // namespace

common::RunStatus run_status(RunOutcome o) {
  switch (o) {
    case RunOutcome::completed:
      return common::RunStatus::completed;
    case RunOutcome::aborted:
      return common::RunStatus::aborted;
    case RunOutcome::failed:
      return common::RunStatus::failed;
  }
  return common::RunStatus::failed;
}

common::EventKind event_kind(RunOutcome o) {
  switch (o) {
    case RunOutcome::completed:
      return common::EventKind::completed;
    case RunOutcome::aborted:
      return common::EventKind::aborted;
    case RunOutcome::failed:
      return common::EventKind::failed;
  }
  return common::EventKind::failed;
}

double max_commanded_nT(const Plan& plan) {
  double m = 0.0;
  for (const auto& s : plan.steps)
    if (s.kind == StepKind::dwell)
      for (double c : s.field_nT) m = std::max(m, std::abs(c));
  return m;
}

RunResult run_plan(const Plan& plan, const Instruments& bench, RunObserver& observer,
                   const RunOptions& options) {
  return Runner(plan, bench, observer, options).run();
}

}  // namespace hb::sequencer
