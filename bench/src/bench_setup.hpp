#pragma once
// Builds the instruments a configuration names. Only this file knows which are simulated:
// everything past it sees the instrument interfaces (product.md "Parts").
#include <memory>
#include <string>

#include "bench_config.hpp"
#include "hb/instruments/clock.hpp"
#include "hb/instruments/coil_controller.hpp"
#include "hb/instruments/magnetometer.hpp"
#include "hb/instruments/power_switch.hpp"
#include "hb/sim/sensor_model.hpp"

namespace hb::bench {

struct BenchInstruments {
  std::unique_ptr<instruments::Clock> clock;
  std::unique_ptr<sim::SimWorld> world;  // the in-process simulated bench, if used
  std::shared_ptr<void> transport;       // keeps real drivers' shared connections alive
  std::unique_ptr<instruments::CoilController> coil;
  std::unique_ptr<instruments::Magnetometer> magnetometer;
  std::unique_ptr<instruments::PowerSwitch> power;  // null for "none"
};

// Throws UsageError for a malformed URI or an unsupported combination, and
// instruments::InstrumentError when a real instrument cannot be reached.
BenchInstruments make_instruments(const BenchConfig& config);

}  // namespace hb::bench
