#include "bench_setup.hpp"

#include "errors.hpp"
#include "hb/sim/sim_instruments.hpp"

namespace hb::bench {

namespace {

BenchInstruments make_simulated(const BenchConfig& config) {
  BenchInstruments b;
  // The in-process bench runs on a virtual clock: the paper's 30-minute procedure takes
  // well under a second (product.md "The main job").
  b.clock = instruments::make_virtual_clock();
  b.world = std::make_unique<sim::SimWorld>(config.sim, *b.clock);
  b.coil = std::make_unique<sim::SimCoilController>(*b.world);
  b.magnetometer = std::make_unique<sim::SimMagnetometer>(*b.world);
  // The simulated controller's relay is the simulated DUT supply: "sim" and "coil-relay"
  // are the same switch here.
  if (config.power != "none") b.power = std::make_unique<sim::SimPowerSwitch>(*b.world);
  return b;
}

}  // namespace

BenchInstruments make_real_instruments(const BenchConfig& config);

BenchInstruments make_instruments(const BenchConfig& config) {
  if (config.coil == "sim" && config.magnetometer == "sim") return make_simulated(config);
  if (config.coil == "sim" || config.magnetometer == "sim")
    throw UsageError(
        "an in-process simulated instrument cannot share a field with a real one: use "
        "\"sim\" for both coil and magnetometer, or run `bench sim` and give both URIs");
  return make_real_instruments(config);
}

}  // namespace hb::bench
