#pragma once
// The switched supply of the device under test (the coil controller's relay, coil 0).
#include "hb/instruments/types.hpp"

namespace hb::instruments {

class PowerSwitch {
 public:
  PowerSwitch() = default;
  PowerSwitch(const PowerSwitch&) = delete;
  PowerSwitch& operator=(const PowerSwitch&) = delete;
  virtual ~PowerSwitch() = default;
  virtual void set_power(bool on) = 0;
  virtual bool power() = 0;
};

}  // namespace hb::instruments
