#include "hb/sequencer/plan.hpp"

#include <array>
#include <utility>

namespace hb::sequencer {

namespace {

constexpr std::array<std::pair<StepKind, const char*>, 4> kKindNames{{
    {StepKind::dwell, "dwell"},
    {StepKind::power_cycle, "power_cycle"},
    {StepKind::prompt, "prompt"},
    {StepKind::wait, "wait"},
}};

constexpr std::array<std::pair<StepRole, calib::Role>, 4> kDwellRoles{{
    {StepRole::zero_field, calib::Role::zero_field},
    {StepRole::fit, calib::Role::fit},
    {StepRole::check, calib::Role::check},
    {StepRole::validation, calib::Role::validation},
}};

template <typename E, std::size_t N>
const char* name_of(const std::array<std::pair<E, const char*>, N>& names, E value) {
  for (const auto& [e, name] : names) {
    if (e == value) return name;
  }
  return "unknown";
}

template <typename E, std::size_t N>
std::optional<E> value_of(const std::array<std::pair<E, const char*>, N>& names,
                          const std::string& s) {
  for (const auto& [e, name] : names) {
    if (s == name) return e;
  }
  return std::nullopt;
}

}  // namespace

const char* to_string(StepKind k) { return name_of(kKindNames, k); }
std::optional<calib::Role> calib_role(StepRole r) {
  for (const auto& [step, role] : kDwellRoles)
    if (step == r) return role;
  return std::nullopt;
}

const char* to_string(StepRole r) {
  const auto role = calib_role(r);
  return role ? calib::to_string(*role) : "none";
}

std::optional<StepKind> step_kind_from_string(const std::string& s) {
  return value_of(kKindNames, s);
}
std::optional<StepRole> step_role_from_string(const std::string& s) {
  if (s == "none") return StepRole::none;
  const auto role = calib::role_from_string(s);
  if (!role) return std::nullopt;
  for (const auto& [step, r] : kDwellRoles)
    if (r == *role) return step;
  return std::nullopt;
}

std::size_t Plan::total_samples() const {
  std::size_t n = 0;
  for (const auto& s : steps) {
    if (s.kind == StepKind::dwell) n += s.samples;
  }
  return n;
}

double Plan::estimated_lab_time_s() const {
  double t = 0.0;
  for (const auto& s : steps) {
    switch (s.kind) {
      case StepKind::dwell:
        t += s.settle_s + static_cast<double>(s.samples) / sensor.rate_hz;
        break;
      case StepKind::power_cycle:
        t += s.off_s + s.on_s;
        break;
      case StepKind::wait:
        t += s.wait_s;
        break;
      case StepKind::prompt:
        // An operator's answer time is unknown; the estimate counts the bench only.
        break;
    }
  }
  return t;
}

}  // namespace hb::sequencer
