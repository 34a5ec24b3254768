#pragma once
// Builds the instruments a configuration names. Only this part of the program knows which are
// simulated: everything past it sees the instrument interfaces.
#include <cstdint>
#include <functional>
#include <memory>
#include <optional>
#include <string>

#include "hb/app/configuration.hpp"
#include "hb/instruments/chamber.hpp"
#include "hb/instruments/clock.hpp"
#include "hb/instruments/coil_controller.hpp"
#include "hb/instruments/magnetometer.hpp"
#include "hb/instruments/power_switch.hpp"
#include "hb/instruments/reference_magnetometer.hpp"
#include "hb/instruments/sensor_catalog.hpp"
#include "hb/sequencer/plan.hpp"

namespace hb::app {

struct InstrumentSet;

struct InstrumentOptions {
  // Replaces the simulated bench's configured seed (a run's --seed, a resumption's draw).
  std::optional<std::uint64_t> seed;
  // > 0: the in-process simulated bench runs at most this many times faster than real time.
  double sim_speed = 0.0;
  // Called with the instruments once they are made, before anything talks to them. The
  // station has watch_instruments() (hb/app/instrument_watch.hpp) replace them by decorators
  // that forward every call and tell what the run reads; nothing else may change.
  std::function<void(InstrumentSet&)> wrap;
};

struct InstrumentSet {
  std::unique_ptr<instruments::Clock> clock;
  // What the instruments share and must outlive them: a simulated world, a Modbus connection.
  std::shared_ptr<void> shared;
  std::unique_ptr<instruments::CoilController> coil;
  std::unique_ptr<instruments::Magnetometer> magnetometer;
  std::unique_ptr<instruments::PowerSwitch> power;  // null for "none"
  // The cage's reference magnetometer; null for "none". No step reads it yet.
  std::unique_ptr<instruments::ReferenceMagnetometer> reference;
  // The temperature chamber the DUT sits in; null for "none". Its setpoints are limited to
  // the sensor's operating range (the sensor catalog).
  std::unique_ptr<instruments::Chamber> chamber;
  double chamber_safe_C = 23.0;  // the configuration's, where a run's end leaves the chamber
  // The simulation's seed, when the bench is simulated: stored with the run.
  std::optional<std::uint64_t> seed;
  // The magnetometer's serial link, which limits the rates a recipe may ask for.
  int sensor_baud = instruments::kHmr2300.factory_baud;
};

// Checks the URIs, the power word, the simulated bench's settings and the options without
// opening anything. InputError naming the configuration and the key.
void check_instrument_settings(const Configuration& config, const InstrumentOptions& options = {});

// InputError for a malformed URI or an unsupported combination, instruments::InstrumentError
// when a real instrument cannot be reached.
InstrumentSet make_instruments(const Configuration& config, const InstrumentOptions& options = {});

// What this bench adds to a recipe's own times, for the estimate of lab time: the coils' lag
// from the configuration's `sim.coil.tau_s` (whose default is the VMS-12's), and the sensor
// as the in-process bench or the HMR2300 driver handles it. InputError for a bad `sim`.
sequencer::InstrumentTiming instrument_timing(const Configuration& config);

// Brings the configured coil system to its safe state and leaves it there (`bench safe`): a
// supply cage ramps every supply to 0 A and switches it off (which making it already does), a
// coil controller gets a zero setpoint and its output off. Holds the bench lease of `db_path`
// meanwhile (InstrumentsBusyError while a live run holds it). Returns what was done, for people.
std::string make_safe(const Configuration& config, const std::string& db_path);

// The simulated bench behind the real protocols, in real time (`bench sim`): the coil
// controller as a Modbus TCP server and the HMR2300 on a pseudo-terminal, one physics model.
class ProtocolSimulator {
 public:
  struct Options {
    std::string coil_host = "127.0.0.1";
    std::uint16_t coil_port = 1502;
    std::optional<std::string> hmr2300_link;  // no sensor without it
    // The supply cage over SCPI: the x, y, z supplies on PORT, PORT+1, PORT+2, and the
    // reference magnetometer. With supplies, the sensor sees the cage's field, not the
    // Modbus controller's.
    std::optional<std::string> supplies_host, refmag_host;
    std::uint16_t supplies_port = 0, refmag_port = 0;
    // The temperature chamber over Modbus TCP; the sensor's temperature follows it.
    std::optional<std::string> chamber_host;
    std::uint16_t chamber_port = 0;
    std::optional<std::uint64_t> seed;
  };
  // Starts serving; InputError for bad settings, std::system_error when it cannot bind.
  ProtocolSimulator(const Configuration& config, const Options& options);
  ~ProtocolSimulator();
  ProtocolSimulator(const ProtocolSimulator&) = delete;
  ProtocolSimulator& operator=(const ProtocolSimulator&) = delete;

  // "ready coil=… hmr2300=… supplies=… refmag=… chamber=… serial=… seed=… faults=N", the line a
  // test or script waits for ("-" for what is not served).
  std::string ready_line() const;
  void stop();

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace hb::app
