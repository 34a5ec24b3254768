// Real instruments by URI (product.md "Instruments are chosen by URI"): the Modbus coil
// controller and the HMR2300, on the real clock.
#include "bench_setup.hpp"
#include "errors.hpp"
#include "hb/hmr2300/hmr2300.hpp"
#include "hb/hmr2300/protocol.hpp"
#include "hb/modbus/coil_controller.hpp"
#include "hb/modbus/endpoint.hpp"

namespace hb::bench {

BenchInstruments make_real_instruments(const BenchConfig& config) {
  modbus::Endpoint endpoint;
  try {
    endpoint = modbus::parse_endpoint_uri(config.coil);
  } catch (const modbus::UriError& e) {
    throw UsageError(std::string("coil: ") + e.what());
  }
  try {
    hmr2300::parse_uri(config.magnetometer);
  } catch (const instruments::InstrumentError& e) {
    throw UsageError(std::string("magnetometer: ") + e.detail() + " in '" + config.magnetometer +
                     "'");
  }
  if (config.power == "sim")
    throw UsageError(
        "power: 'sim' is the in-process simulated relay; with a real coil controller use "
        "'coil-relay' (its coil 0) or 'none'");

  BenchInstruments b;
  b.clock = instruments::make_real_clock();
  auto connection = std::make_shared<modbus::Connection>(endpoint);
  b.transport = connection;
  b.coil = std::make_unique<modbus::ModbusCoilController>(connection, *b.clock);
  b.magnetometer = hmr2300::Hmr2300::from_uri(config.magnetometer, *b.clock);
  if (config.power == "coil-relay")
    b.power = std::make_unique<modbus::ModbusPowerSwitch>(connection);
  return b;
}

}  // namespace hb::bench
