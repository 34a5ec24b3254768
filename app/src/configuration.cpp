#include "hb/app/configuration.hpp"

#include "hb/app/instrument_factory.hpp"
#include "hb/common/errors.hpp"

namespace hb::app {

common::Json Configuration::to_json() const {
  common::Json j = {{"coil", coil}, {"magnetometer", magnetometer}, {"power", power}};
  if (reference_magnetometer != "none") j["reference_magnetometer"] = reference_magnetometer;
  if (chamber != "none") j["chamber"] = chamber;
  if (chamber_safe_C != Configuration{}.chamber_safe_C) j["chamber_safe_C"] = chamber_safe_C;
  if (!cage.empty()) j["cage"] = cage;
  if (!sim.empty()) j["sim"] = sim;
  if (station != analysis::StationProfile{}) j["station"] = analysis::to_json(station);
  return j;
}

Configuration load_configuration(const std::optional<std::string>& path) {
  if (!path) return Configuration{};
  try {
    return configuration_from_json(common::parse_json(common::read_text_file(*path), *path), *path);
  } catch (const common::JsonError& e) {
    throw common::InputError(e.what());
  }
}

void override_instruments(Configuration& config, const std::optional<std::string>& coil,
                          const std::optional<std::string>& magnetometer,
                          const std::optional<std::string>& power) {
  if (coil) {
    config.coil = *coil;
    config.coil_option = "--coil";
  }
  if (magnetometer) {
    config.magnetometer = *magnetometer;
    config.magnetometer_option = "--mag";
  }
  if (power) config.power = *power;
}

Configuration configuration_from_json(const common::Json& j, const std::string& where) {
  Configuration config;
  config.source = where;
  try {
    const common::JsonReader r(j, where);
    r.object({"coil", "magnetometer", "power", "reference_magnetometer", "chamber",
              "chamber_safe_C", "cage", "sim", "station"});
    if (const auto v = r.get("coil")) config.coil = v->string(true);
    if (const auto v = r.get("magnetometer")) config.magnetometer = v->string(true);
    if (const auto v = r.get("power")) config.power = v->choice({"sim", "coil-relay", "none"});
    if (const auto v = r.get("reference_magnetometer"))
      config.reference_magnetometer = v->string(true);
    if (const auto v = r.get("chamber")) config.chamber = v->string(true);
    // A room's temperature, give or take: the DUT is handled when the run ends.
    if (const auto v = r.get("chamber_safe_C")) {
      config.chamber_safe_C = v->number();
      if (config.chamber_safe_C < 10.0 || config.chamber_safe_C > 35.0)
        v->fail("must be a room's temperature, 10 to 35 °C");
    }
    if (const auto v = r.get("cage")) config.cage = v->json();
    if (const auto v = r.get("sim")) config.sim = v->json();
    if (const auto v = r.get("station")) config.station = analysis::station_from_json(*v);
  } catch (const common::JsonError& e) {
    throw common::InputError(e.what());
  }
  check_instrument_settings(config);
  return config;
}

}  // namespace hb::app
