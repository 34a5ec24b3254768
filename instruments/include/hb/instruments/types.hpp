#pragma once
// Plain data shared by every instrument interface. No transport headers here: a
// caller of an interface never compiles libmodbus or Asio.
#include <array>
#include <stdexcept>
#include <string>

namespace hb::instruments {

// A field or other 3-vector in the coil ("ideal") frame or the sensor frame: (x, y, z).
using Vec3 = std::array<double, 3>;

struct Identity {
  std::string model;
  std::string serial;
  std::string firmware;  // or the protocol version, for a coil controller
};

// The one error kind of the instruments layer: what failed (instrument, operation) and why.
// `transient` is true for failures a bounded retry may cure (a dropped connection, a late
// reply, one bad frame); false for persistent ones (a latched fault, an open interlock).
class InstrumentError : public std::runtime_error {
 public:
  InstrumentError(std::string instrument, std::string operation, std::string detail,
                  bool transient = false)
      : std::runtime_error(instrument + ": " + operation + ": " + detail),
        instrument_(std::move(instrument)),
        operation_(std::move(operation)),
        detail_(std::move(detail)),
        transient_(transient) {}
  const std::string& instrument() const { return instrument_; }
  const std::string& operation() const { return operation_; }
  const std::string& detail() const { return detail_; }
  bool transient() const { return transient_; }

 private:
  std::string instrument_;
  std::string operation_;
  std::string detail_;
  bool transient_;
};

}  // namespace hb::instruments
