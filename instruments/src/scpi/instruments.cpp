#include "hb/scpi/instruments.hpp"

#include <cmath>

namespace hb::scpi {

namespace {

constexpr double kNanoteslaPerTesla = 1e9;

double checked(const Session& s, const char* operation, double value) {
  if (!std::isfinite(value))
    throw ScpiError(s.instrument(), operation, "value is not finite: nothing sent", false);
  return value;
}

}  // namespace

instruments::Identity to_identity(const Idn& idn) {
  return {idn.maker + " " + idn.model, idn.serial, idn.firmware};
}

ScpiSupply::ScpiSupply(std::shared_ptr<Session> session) : session_(std::move(session)) {}

instruments::Identity ScpiSupply::identify() { return to_identity(session_->identify()); }

void ScpiSupply::set_current_A(double current_A) {
  session_->command("set_current",
                    "CURR " + format_number(checked(*session_, "set_current", current_A)));
}

double ScpiSupply::current_setpoint_A() {
  return session_->query_number("current_setpoint", "CURR?");
}

double ScpiSupply::measure_current_A() {
  return session_->query_number("measure_current", "MEAS:CURR?");
}

void ScpiSupply::set_compliance_V(double voltage_V) {
  session_->command("set_compliance",
                    "VOLT " + format_number(checked(*session_, "set_compliance", voltage_V)));
}

double ScpiSupply::measure_voltage_V() {
  return session_->query_number("measure_voltage", "MEAS:VOLT?");
}

void ScpiSupply::set_output(bool on) {
  session_->command("set_output", on ? "OUTP ON" : "OUTP OFF");
}

bool ScpiSupply::output() {
  const std::string reply = session_->query("output", "OUTP?");
  const auto on = parse_bool(reply);
  if (!on) {
    session_->close();
    throw ScpiError(session_->instrument(), "output", "reply '" + reply + "' to 'OUTP?' is not 0/1",
                    true);
  }
  return *on;
}

void ScpiSupply::reset() { session_->reset(); }

ScpiReferenceMagnetometer::ScpiReferenceMagnetometer(std::shared_ptr<Session> session)
    : session_(std::move(session)) {}

void ScpiReferenceMagnetometer::ensure_units() {
  // A restarted device may come back in gauss: the unit is set again on every new connection.
  if (units_generation_ != 0 && units_generation_ == session_->generation()) return;
  session_->command("set_units", "UNIT:FIELD T");
  units_generation_ = session_->generation();
}

instruments::Identity ScpiReferenceMagnetometer::identify() {
  const auto id = to_identity(session_->identify());
  ensure_units();
  return id;
}

instruments::Vec3 ScpiReferenceMagnetometer::read_field_nT() {
  ensure_units();
  const std::string reply = session_->query("read_field", "FETC:FIELD? ALL");
  const auto values = parse_numbers(reply);
  if (!values || values->size() != 3) {
    session_->close();
    throw ScpiError(session_->instrument(), "read_field",
                    "reply '" + reply + "' to 'FETC:FIELD? ALL' is not three numbers", true);
  }
  return {(*values)[0] * kNanoteslaPerTesla, (*values)[1] * kNanoteslaPerTesla,
          (*values)[2] * kNanoteslaPerTesla};
}

}  // namespace hb::scpi
