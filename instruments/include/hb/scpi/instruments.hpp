#pragma once
// The SCPI instruments of a supply cage: a bipolar current supply per axis
// (docs/protocols/scpi-supply.md) and the reference magnetometer
// (docs/protocols/reference-magnetometer.md), each on its own Session.
#include <memory>

#include "hb/instruments/current_supply.hpp"
#include "hb/instruments/reference_magnetometer.hpp"
#include "hb/scpi/session.hpp"

namespace hb::scpi {

// Identity from *IDN?: model "maker model", serial, firmware.
instruments::Identity to_identity(const Idn& idn);

class ScpiSupply final : public instruments::CurrentSupply {
 public:
  explicit ScpiSupply(std::shared_ptr<Session> session);
  instruments::Identity identify() override;         // *IDN?
  void set_current_A(double current_A) override;     // CURR <A>
  double current_setpoint_A() override;              // CURR?
  double measure_current_A() override;               // MEAS:CURR?
  void set_compliance_V(double voltage_V) override;  // VOLT <V>
  double measure_voltage_V() override;               // MEAS:VOLT?
  void set_output(bool on) override;                 // OUTP ON|OFF
  bool output() override;                            // OUTP?
  void reset() override;                             // *RST, *CLS
  Session& session() { return *session_; }

 private:
  std::shared_ptr<Session> session_;
};

class ScpiReferenceMagnetometer final : public instruments::ReferenceMagnetometer {
 public:
  explicit ScpiReferenceMagnetometer(std::shared_ptr<Session> session);
  // *IDN?, and on the first call UNIT:FIELD T so that every reading is in tesla.
  instruments::Identity identify() override;
  // FETC:FIELD? ALL: "x,y,z" in tesla, converted to nT here.
  instruments::Vec3 read_field_nT() override;

 private:
  void ensure_units();
  std::shared_ptr<Session> session_;
  std::uint64_t units_generation_ = 0;  // the session generation UNIT was sent on
};

}  // namespace hb::scpi
