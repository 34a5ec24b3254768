#pragma once
// One bipolar current supply driving one coil axis, as a coil system made of supplies needs it
// (docs/protocols/scpi-supply.md). Implemented by the SCPI driver and by the simulator.
#include "hb/instruments/types.hpp"

namespace hb::instruments {

class CurrentSupply {
 public:
  CurrentSupply() = default;
  CurrentSupply(const CurrentSupply&) = delete;  // unique ownership of hardware
  CurrentSupply& operator=(const CurrentSupply&) = delete;
  virtual ~CurrentSupply() = default;

  virtual Identity identify() = 0;
  // The programmed current; the supply regulates to it while its output is on. Negative
  // values reverse the current (a bipolar supply).
  virtual void set_current_A(double current_A) = 0;
  virtual double current_setpoint_A() = 0;
  virtual double measure_current_A() = 0;  // what flows, lagging the setpoint by L/R
  // The voltage compliance: the most the supply applies to drive its current.
  virtual void set_compliance_V(double voltage_V) = 0;
  virtual double measure_voltage_V() = 0;
  virtual void set_output(bool on) = 0;
  virtual bool output() = 0;
  // The device's state to known defaults (output off, 0 A) and its error queue cleared.
  virtual void reset() = 0;
};

}  // namespace hb::instruments
