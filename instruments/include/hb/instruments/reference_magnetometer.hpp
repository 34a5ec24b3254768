#pragma once
// A reference magnetometer at the centre of the coil system, traced by its own certificate
// (docs/protocols/reference-magnetometer.md). Implemented by the SCPI driver and by the
// simulator. Not the device under test: that is a Magnetometer.
#include "hb/instruments/types.hpp"

namespace hb::instruments {

class ReferenceMagnetometer {
 public:
  ReferenceMagnetometer() = default;
  ReferenceMagnetometer(const ReferenceMagnetometer&) = delete;
  ReferenceMagnetometer& operator=(const ReferenceMagnetometer&) = delete;
  virtual ~ReferenceMagnetometer() = default;

  virtual Identity identify() = 0;
  // One reading of the three axes, in the coil frame, converted to nT in the driver.
  virtual Vec3 read_field_nT() = 0;
};

}  // namespace hb::instruments
