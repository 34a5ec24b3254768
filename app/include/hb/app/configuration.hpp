#pragma once
// The bench configuration file (--config, JSON): which instruments to use, and the settings
// of the simulated bench when it is one of them. Command-line flags override the file.
#include <optional>
#include <string>

#include "hb/analysis/station_profile.hpp"
#include "hb/common/json_reader.hpp"

namespace hb::app {

struct Configuration {
  // sim | modbus-tcp://… | modbus-rtu://… | sim-supplies | scpi-supplies://H:P,H:P,H:P
  std::string coil = "sim";
  std::string magnetometer = "sim";             // sim | hmr2300://…
  std::string power = "sim";                    // sim | coil-relay | none
  std::string reference_magnetometer = "none";  // none | sim | scpi://… | scpi-serial://…
  std::string chamber = "none";                 // none | sim | modbus-tcp://… | modbus-rtu://…
  // Where the chamber is left, stopped, when a run with it ends or is aborted.
  double chamber_safe_C = 23.0;
  // A supply cage's calibration and limits (docs/cage.md); only the instrument factory reads it.
  common::Json cage = common::Json::object();
  // The simulated bench's own object; only the instrument factory reads it.
  common::Json sim = common::Json::object();
  // The laboratory, the reference standard and its uncertainty terms.
  analysis::StationProfile station;
  // Where this configuration came from, for errors: a file, or a stored run; and the
  // command-line options that replaced its instruments ("--coil", "--mag"), which errors
  // about those name instead.
  std::string source = "(built-in defaults)";
  std::optional<std::string> coil_option, magnetometer_option;

  // As a configuration file says it (what a run stores, and what resume reads back).
  common::Json to_json() const;
};

// The file (or the built-in defaults without one), checked whole: unknown keys, malformed
// URIs and a bad `sim` or `station` object are InputErrors naming the file and the key.
Configuration load_configuration(const std::optional<std::string>& path);
// The same from parsed JSON; `where` names its origin in errors.
Configuration configuration_from_json(const common::Json& j, const std::string& where);
// The command line's instruments in place of the file's (`--coil`, `--mag`, `--power`), each
// remembered as an option so an error about it names the option.
void override_instruments(Configuration& config, const std::optional<std::string>& coil,
                          const std::optional<std::string>& magnetometer,
                          const std::optional<std::string>& power);

}  // namespace hb::app
