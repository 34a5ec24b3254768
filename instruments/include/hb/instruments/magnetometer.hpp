#pragma once
// The magnetometer under test, as the sequencer needs it. Implemented by the HMR2300 serial
// driver and by the simulator.
#include <cstddef>
#include <cstdint>
#include <string>
#include <vector>

#include "hb/instruments/types.hpp"

namespace hb::instruments {

enum class OutputFormat { ascii, binary };
const char* to_string(OutputFormat f);

struct MagnetometerSettings {
  double rate_hz = 10.0;
  OutputFormat format = OutputFormat::ascii;
};

struct MagSample {
  double t_s = 0.0;                   // on the run's Clock
  Vec3 field_nT{};                    // converted once, in the driver (15 000 counts/G)
  std::array<std::int32_t, 3> raw{};  // counts as the sensor sent them
  bool valid = true;                  // false: after power-up or set/reset, framing error
};

struct MagnetometerCounters {
  std::uint64_t frames = 0;
  std::uint64_t bad_frames = 0;
  std::uint64_t resyncs = 0;
};

class Magnetometer {
 public:
  Magnetometer() = default;
  Magnetometer(const Magnetometer&) = delete;
  Magnetometer& operator=(const Magnetometer&) = delete;
  virtual ~Magnetometer() = default;

  virtual Identity identify() = 0;  // serial is the DUT serial of every report
  // Stops any stream, applies rate and format. Called again after every power cycle.
  virtual void configure(const MagnetometerSettings& settings) = 0;
  virtual void start_stream() = 0;
  virtual void stop_stream() = 0;
  // Waits for the next `n` readings of the running stream (valid and invalid alike), in
  // order; a driver may hand out readings queued before the call, so callers select by
  // MagSample::t_s. Throws InstrumentError when no reading arrives within `timeout_s`.
  virtual std::vector<MagSample> read(std::size_t n, double timeout_s) = 0;
  // The sensor was power-cycled: forget stream state; configure() follows.
  virtual void power_cycled() = 0;
  virtual MagnetometerCounters counters() const = 0;
};

}  // namespace hb::instruments
