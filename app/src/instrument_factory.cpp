#include "hb/app/instrument_factory.hpp"

#include <cmath>

#include <fmt/format.h>

#include "hb/app/instrument_lease.hpp"
#include "hb/cage/supply_cage.hpp"
#include "hb/common/errors.hpp"
#include "hb/common/json_reader.hpp"
#include "hb/hmr2300/hmr2300.hpp"
#include "hb/hmr2300/protocol.hpp"
#include "hb/instruments/sensor_catalog.hpp"
#include "hb/modbus/chamber.hpp"
#include "hb/modbus/coil_controller.hpp"
#include "hb/modbus/endpoint.hpp"
#include "hb/scpi/endpoint.hpp"
#include "hb/scpi/instruments.hpp"
#include "hb/sim/chamber_server.hpp"
#include "hb/sim/hmr2300_pty.hpp"
#include "hb/sim/modbus_server.hpp"
#include "hb/sim/scpi_server.hpp"
#include "hb/sim/sim_config.hpp"
#include "hb/sim/sim_instruments.hpp"
#include "hb/sim/supply_cage.hpp"

namespace hb::app {

namespace {

constexpr const char* kSim = "sim";
constexpr const char* kSimSupplies = "sim-supplies";
constexpr std::string_view kSuppliesScheme = "scpi-supplies://";

bool supply_cage(const Configuration& c) {
  return c.coil == kSimSupplies || c.coil.rfind(kSuppliesScheme, 0) == 0;
}
bool simulated_coil(const Configuration& c) { return c.coil == kSim || c.coil == kSimSupplies; }
bool simulated(const Configuration& c) { return simulated_coil(c) && c.magnetometer == kSim; }

cage::CageConfig cage_config(const Configuration& config) {
  try {
    return cage::cage_config_from_json(common::JsonReader(config.cage, config.source, "cage"));
  } catch (const common::JsonError& e) {
    throw common::InputError(e.what());
  }
}

// The calibration a supply cage is driven with: the configuration's; for the simulated cage
// without one, the simulation's own truth (so a run works before the coil system has been
// calibrated).
cage::CageCalibration cage_calibration(const Configuration& config, const sim::SimConfig& s) {
  if (const auto c = cage_config(config).calibration) return *c;
  if (config.coil != kSimSupplies)
    throw common::InputError(config.source +
                             ": cage: a supply cage needs its calibration: coil_matrix_nT_per_A "
                             "and ambient_nT (docs/cage.md)");
  return {s.cage.coil_matrix_nT_per_A, s.cage.ambient_nT};
}

// The simulated bench of a supply cage: what its instruments share and must outlive them.
struct SimCageBench {
  SimCageBench(const sim::SimConfig& s, instruments::Clock& clock)
      : world(s, clock), cage(s, clock) {
    world.field_source = [this](double t_s) { return cage.field_nT(t_s); };
  }
  sim::SimWorld world;
  sim::SimCage cage;
};

// Figures of the simulated bench that a real one could have, each refused at its key: a
// reader of the sim object takes any finite number, and one far out (an offset of 1e300 nT)
// came out only at the fit, as "paper: needs a zero-field step". The sensor cannot report
// beyond its full scale (the sensor catalog: ±200 000 nT for the HMR2300), so its offsets and
// noise must lie within it; a gain or cross-axis coupling beyond 2 is no working sensor; the
// coils cannot make a field beyond their limit, nor noise beyond it; a field loop slower than
// 60 s would never settle in a dwell.
void check_physical(const sim::SimConfig& s, const common::Json& json, const std::string& file) {
  const common::JsonReader sim(json, file, "sim");
  const auto* facts = instruments::find_sensor_model(s.sensor.model);
  const double full_scale_nT = (facts ? facts : &instruments::kHmr2300)->full_scale_nT();
  const std::string within_scale =
      fmt::format("must be within the sensor's full scale, ±{:.0f} nT", full_scale_nT);
  auto each_number = [](const common::JsonReader& r, auto&& check) {
    if (r.json().is_number()) return check(r);
    for (std::size_t i = 0; i < r.json().size(); ++i) {
      const auto item = r[i];
      if (item.json().is_number())
        check(item);
      else
        for (std::size_t k = 0; k < item.json().size(); ++k) check(item[k]);
    }
  };
  auto at_most = [](double limit, const std::string& why) {
    return [limit, why](const common::JsonReader& r) {
      if (std::abs(r.json().get<double>()) > limit) r.fail(why);
    };
  };
  if (const auto sensor = sim.get("sensor")) {
    for (const char* key : {"B0_nT", "b_ij_nT", "b_nT", "noise_nT", "session_sigma_nT"})
      if (const auto v = sensor->get(key)) each_number(*v, at_most(full_scale_nT, within_scale));
    if (const auto v = sensor->get("A"))
      each_number(*v, at_most(2.0,
                              "must be within ±2: a gain or coupling beyond it is no "
                              "working sensor"));
  }
  if (const auto coil = sim.get("coil")) {
    if (const auto v = coil->get("noise_nT"))
      each_number(*v, at_most(s.coil.field_limit_nT,
                              fmt::format("must be within the coils' field limit, {:.0f} nT",
                                          s.coil.field_limit_nT)));
    if (const auto v = coil->get("tau_s"))
      each_number(*v, at_most(60.0, "must be at most 60 s: a field that slow never settles"));
  }
}

sim::SimConfig sim_config(const Configuration& config, std::optional<std::uint64_t> seed) {
  sim::SimConfig s;
  try {
    s = sim::sim_config_from_json(config.sim, config.source, "sim");
    check_physical(s, config.sim, config.source);
  } catch (const common::JsonError& e) {
    throw common::InputError(e.what());
  }
  if (seed) s.seed = *seed;
  return s;
}

// The sensor's operating range, which every chamber setpoint must respect. The bench knows one
// sensor family; a simulated one names its model.
instruments::TemperatureRange sensor_operating_range(const std::string& model) {
  const auto* facts = instruments::find_sensor_model(model);
  const auto& f = facts ? *facts : instruments::kHmr2300;
  return {f.operating_min_C, f.operating_max_C};
}

bool chamber_uri(const Configuration& c) { return c.chamber != "none" && c.chamber != kSim; }

modbus::Endpoint chamber_endpoint(const Configuration& config) {
  try {
    return modbus::parse_endpoint_uri(config.chamber);
  } catch (const common::UriError& e) {
    throw common::InputError(config.source + ": chamber: " + e.what());
  }
}

InstrumentSet make_simulated_cage(const Configuration& config, const sim::SimConfig& s,
                                  InstrumentSet b) {
  auto bench = std::make_shared<SimCageBench>(s, *b.clock);
  std::array<std::unique_ptr<instruments::CurrentSupply>, 3> supplies;
  for (std::size_t i = 0; i < 3; ++i)
    supplies[i] = std::make_unique<sim::SimSupply>(bench->cage.supply(i));
  b.coil = std::make_unique<cage::SupplyCage>(std::move(supplies), cage_calibration(config, s),
                                              cage_config(config).limits, *b.clock);
  b.magnetometer = std::make_unique<sim::SimMagnetometer>(bench->world);
  if (config.power != "none") b.power = std::make_unique<sim::SimPowerSwitch>(bench->world);
  if (config.reference_magnetometer == kSim)
    b.reference = std::make_unique<sim::SimReferenceMagnetometer>(bench->cage);
  if (config.chamber == kSim)
    b.chamber = std::make_unique<sim::SimChamber>(bench->world.chamber,
                                                  sensor_operating_range(s.sensor.model));
  b.shared = bench;
  b.seed = s.seed;
  b.sensor_baud = sim::SensorSettings{}.baud;
  return b;
}

InstrumentSet make_simulated(const Configuration& config, const InstrumentOptions& options) {
  InstrumentSet b;
  // The in-process bench runs on a virtual clock: the paper's 30-minute procedure takes
  // well under a second, unless it is paced to be watched.
  b.clock = options.sim_speed > 0.0 ? instruments::make_paced_clock(options.sim_speed)
                                    : instruments::make_virtual_clock();
  const sim::SimConfig s = sim_config(config, options.seed);
  if (config.coil == kSimSupplies) return make_simulated_cage(config, s, std::move(b));
  auto world = std::make_shared<sim::SimWorld>(s, *b.clock);
  b.coil = std::make_unique<sim::SimCoilController>(*world);
  b.magnetometer = std::make_unique<sim::SimMagnetometer>(*world);
  // The simulated controller's relay is the simulated DUT supply: "sim" and "coil-relay"
  // are the same switch here.
  if (config.power != "none") b.power = std::make_unique<sim::SimPowerSwitch>(*world);
  if (config.chamber == kSim)
    b.chamber =
        std::make_unique<sim::SimChamber>(world->chamber, sensor_operating_range(s.sensor.model));
  b.shared = world;
  b.seed = s.seed;
  b.sensor_baud = sim::SensorSettings{}.baud;  // the simulated sensor starts at its factory baud
  return b;
}

modbus::Endpoint coil_endpoint(const Configuration& config) {
  try {
    return modbus::parse_endpoint_uri(config.coil);
  } catch (const common::UriError& e) {
    throw common::InputError((config.coil_option ? *config.coil_option : config.source + ": coil") +
                             ": " + e.what());
  }
}

void check_magnetometer_uri(const Configuration& config) {
  try {
    hmr2300::parse_uri(config.magnetometer);
  } catch (const common::UriError& e) {
    throw common::InputError((config.magnetometer_option ? *config.magnetometer_option
                                                         : config.source + ": magnetometer") +
                             ": " + e.what());
  }
}

std::array<scpi::TcpEndpoint, 3> supplies_endpoints(const Configuration& config) {
  try {
    return scpi::parse_supplies_uri(config.coil);
  } catch (const common::UriError& e) {
    throw common::InputError((config.coil_option ? *config.coil_option : config.source + ": coil") +
                             ": " + e.what());
  }
}

std::optional<scpi::Endpoint> reference_endpoint(const Configuration& config) {
  if (config.reference_magnetometer == "none" || config.reference_magnetometer == kSim)
    return std::nullopt;
  try {
    return scpi::parse_endpoint_uri(config.reference_magnetometer);
  } catch (const common::UriError& e) {
    throw common::InputError(config.source + ": reference_magnetometer: " + e.what());
  }
}

InstrumentSet make_real_cage(const Configuration& config) {
  const auto endpoints = supplies_endpoints(config);
  const auto calibration = cage_calibration(config, sim::SimConfig{});
  check_magnetometer_uri(config);
  InstrumentSet b;
  b.clock = instruments::make_real_clock();
  std::array<std::unique_ptr<instruments::CurrentSupply>, 3> supplies;
  static constexpr const char* kNames[] = {"supply x", "supply y", "supply z"};
  for (std::size_t i = 0; i < 3; ++i) {
    auto session = std::make_shared<scpi::Session>(endpoints[i], scpi::SessionOptions{}, kNames[i]);
    supplies[i] = std::make_unique<scpi::ScpiSupply>(session);
  }
  // Made last but one: making the cage moves the supplies (to their safe state).
  b.magnetometer = hmr2300::Hmr2300::from_uri(config.magnetometer, *b.clock);
  b.sensor_baud = hmr2300::parse_uri(config.magnetometer).baud;
  b.coil = std::make_unique<cage::SupplyCage>(std::move(supplies), calibration,
                                              cage_config(config).limits, *b.clock);
  if (const auto ep = reference_endpoint(config))
    b.reference = std::make_unique<scpi::ScpiReferenceMagnetometer>(
        std::make_shared<scpi::Session>(*ep, scpi::SessionOptions{}, "reference magnetometer"));
  if (chamber_uri(config))
    b.chamber = std::make_unique<modbus::ModbusChamber>(chamber_endpoint(config),
                                                        sensor_operating_range("HMR2300"));
  return b;
}

InstrumentSet make_real(const Configuration& config) {
  if (supply_cage(config)) return make_real_cage(config);
  const modbus::Endpoint endpoint = coil_endpoint(config);
  check_magnetometer_uri(config);
  InstrumentSet b;
  b.clock = instruments::make_real_clock();
  auto connection = std::make_shared<modbus::Connection>(endpoint);
  b.shared = connection;
  b.coil = std::make_unique<modbus::ModbusCoilController>(connection, *b.clock);
  b.magnetometer = hmr2300::Hmr2300::from_uri(config.magnetometer, *b.clock);
  b.sensor_baud = hmr2300::parse_uri(config.magnetometer).baud;
  if (config.power == "coil-relay")
    b.power = std::make_unique<modbus::ModbusPowerSwitch>(connection);
  if (chamber_uri(config))
    b.chamber = std::make_unique<modbus::ModbusChamber>(chamber_endpoint(config),
                                                        sensor_operating_range("HMR2300"));
  return b;
}

}  // namespace

void check_instrument_settings(const Configuration& config, const InstrumentOptions& options) {
  if (!(options.sim_speed >= 0.0)) throw common::InputError("--sim-speed: must be > 0");
  // Checked with real instruments too: one file may configure a bench and the `bench sim`
  // it talks to.
  sim_config(config, std::nullopt);
  cage_config(config);
  if (chamber_uri(config)) chamber_endpoint(config);
  if (config.coil == kSimSupplies) {
    // The simulated DUT sees the simulated cage's field: both in process or neither.
    if (config.magnetometer != kSim)
      throw common::InputError("coil 'sim-supplies' is in process: the magnetometer must be 'sim'");
  }
  if (simulated(config)) {
    reference_endpoint(config);
    if (config.reference_magnetometer != "none" &&
        (config.reference_magnetometer != kSim || config.coil != kSimSupplies))
      throw common::InputError(
          "reference_magnetometer: only 'sim' (with coil 'sim-supplies') or 'none' reads the "
          "in-process simulated field");
    if (chamber_uri(config))
      throw common::InputError(
          "chamber: the in-process simulated sensor sits in the in-process chamber: use 'sim' "
          "or 'none', or run `bench sim --chamber-listen` and give every URI");
    return;
  }
  if (options.sim_speed > 0.0)
    throw common::InputError(
        "--sim-speed paces the in-process simulated bench only (coil and magnetometer \"sim\")");
  if (config.coil == kSim || config.magnetometer == kSim)
    throw common::InputError(
        "an in-process simulated instrument cannot share a field with a real one: use "
        "\"sim\" for both coil and magnetometer, or run `bench sim` and give both URIs");
  if (config.chamber == kSim)
    throw common::InputError(
        "chamber: 'sim' is the in-process chamber of the in-process simulated sensor; with real "
        "instruments give its modbus-tcp:// or modbus-rtu:// URI or 'none'");
  if (config.reference_magnetometer == kSim)
    throw common::InputError(
        "reference_magnetometer: 'sim' reads the in-process simulated cage (coil "
        "'sim-supplies'); with real instruments give its scpi:// URI or 'none'");
  check_magnetometer_uri(config);
  reference_endpoint(config);
  if (supply_cage(config)) {
    // The calibration is not required here: `bench calibrate-coils` reads a configuration
    // that has none yet. make_instruments() refuses a cage without one, before connecting.
    supplies_endpoints(config);
    if (config.power != "none")
      throw common::InputError(
          "power: a supply cage has no DUT relay: use 'none' and power the sensor yourself");
    return;
  }
  coil_endpoint(config);
  if (config.power == kSim)
    throw common::InputError(
        "power: 'sim' is the in-process simulated relay; with a real coil controller use "
        "'coil-relay' (its coil 0) or 'none'");
}

InstrumentSet make_instruments(const Configuration& config, const InstrumentOptions& options) {
  check_instrument_settings(config, options);
  InstrumentSet b = simulated(config) ? make_simulated(config, options) : make_real(config);
  b.chamber_safe_C = config.chamber_safe_C;
  if (options.wrap) options.wrap(b);
  return b;
}

sequencer::InstrumentTiming instrument_timing(const Configuration& config) {
  sequencer::InstrumentTiming t;
  // A real controller is taken to settle like the simulated one (the configuration's truth,
  // or its default): the same `sim` object also describes the `bench sim` a bench talks to.
  const sim::SimConfig s = sim_config(config, std::nullopt);
  t.coil_tau_s = supply_cage(config) ? s.cage.tau_s : s.coil.tau_s;
  // A real chamber is taken to lag like the simulated one, as the coils are.
  t.chamber_tau_s = s.chamber.tau_s;
  t.room_C = config.chamber_safe_C;
  if (simulated(config)) {
    // The in-process sensor takes no time to configure or stop, and has no buffer: the
    // invalid readings after a power-up come at the start of the next dwell
    // (docs/simulation.md), not during its settle.
    t.sensor_configure_s = 0.0;
    t.sensor_stop_s = 0.0;
    t.invalid_after_power_up = sim::SensorModel::kInvalidAfterPulse;
  }
  return t;
}

std::string make_safe(const Configuration& config, const std::string& db_path) {
  const auto lease = InstrumentLease::take(db_path, "bench safe");
  InstrumentSet b = make_instruments(config);
  if (supply_cage(config))
    return "supply cage: every supply ramped to 0 A and its output switched off";
  b.coil->set_field({0.0, 0.0, 0.0});
  b.coil->set_output(false);
  return "coil controller: setpoint zero, output off";
}

struct ProtocolSimulator::Impl {
  std::unique_ptr<instruments::Clock> clock = instruments::make_real_clock();
  sim::SimConfig config;
  std::unique_ptr<sim::SimWorld> world;
  std::unique_ptr<sim::ModbusServer> coil_server;
  std::unique_ptr<sim::Hmr2300Pty> sensor_server;
  std::string link;
  std::unique_ptr<sim::SimCage> cage;
  std::array<std::unique_ptr<sim::ScpiServer>, 3> supply_servers;
  std::unique_ptr<sim::ScpiServer> refmag_server;
  std::unique_ptr<sim::ChamberServer> chamber_server;
};

ProtocolSimulator::ProtocolSimulator(const Configuration& config, const Options& options)
    : impl_(std::make_unique<Impl>()) {
  impl_->config = sim_config(config, options.seed);
  impl_->world = std::make_unique<sim::SimWorld>(impl_->config, *impl_->clock);
  auto& world = *impl_->world;
  if (options.supplies_host || options.refmag_host) {
    impl_->cage = std::make_unique<sim::SimCage>(impl_->config, *impl_->clock);
    if (options.supplies_host) {
      // Set before the sensor's server starts reading it.
      world.field_source = [cage = impl_->cage.get()](double t_s) { return cage->field_nT(t_s); };
      impl_->supply_servers =
          sim::start_supply_servers(*impl_->cage, *options.supplies_host, options.supplies_port);
    }
    if (options.refmag_host) {
      impl_->refmag_server =
          sim::ScpiServer::reference(*impl_->cage, *options.refmag_host, options.refmag_port);
      impl_->refmag_server->start();
    }
  }
  if (options.chamber_host) {
    impl_->chamber_server = std::make_unique<sim::ChamberServer>(
        world.chamber, *options.chamber_host, options.chamber_port);
    impl_->chamber_server->start();
  }
  // The config's sim.faults schedule goes to both servers; each drives its own timed faults
  // from its serving loop, so no fault thread runs here.
  impl_->coil_server =
      std::make_unique<sim::ModbusServer>(world.coil, options.coil_host, options.coil_port);
  impl_->coil_server->set_fault_schedule(world.faults, *impl_->clock);
  impl_->coil_server->start();
  if (options.hmr2300_link) {
    impl_->link = *options.hmr2300_link;
    impl_->sensor_server =
        std::make_unique<sim::Hmr2300Pty>(world.sensor, *impl_->clock, impl_->link);
    impl_->sensor_server->set_fault_schedule(world.faults,
                                             [&world](bool on) { world.coil.set_dut_power(on); });
    impl_->sensor_server->start();
  }
}

ProtocolSimulator::~ProtocolSimulator() { stop(); }

std::string ProtocolSimulator::ready_line() const {
  std::string supplies = "-";
  if (impl_->supply_servers[0]) {
    // scpi://H:P of each server, joined into the one URI a configuration names the cage by.
    constexpr std::size_t kScheme = std::string_view("scpi://").size();
    supplies = "scpi-supplies://";
    for (std::size_t i = 0; i < 3; ++i)
      supplies += (i ? "," : "") + impl_->supply_servers[i]->uri().substr(kScheme);
  }
  return fmt::format(
      "ready coil={} hmr2300={} supplies={} refmag={} chamber={} serial={} seed={} faults={}",
      impl_->coil_server->uri(), impl_->link.empty() ? "-" : impl_->link, supplies,
      impl_->refmag_server ? impl_->refmag_server->uri() : "-",
      impl_->chamber_server ? impl_->chamber_server->uri() : "-", impl_->config.sensor.serial,
      impl_->config.seed, impl_->world->faults->size());
}

void ProtocolSimulator::stop() {
  if (impl_->chamber_server) impl_->chamber_server->stop();
  if (impl_->refmag_server) impl_->refmag_server->stop();
  for (auto& server : impl_->supply_servers)
    if (server) server->stop();
  if (impl_->sensor_server) impl_->sensor_server->stop();
  if (impl_->coil_server) impl_->coil_server->stop();
}

}  // namespace hb::app
