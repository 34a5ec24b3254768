// The "sim" object of the bench configuration on arbitrary text, read as a configuration
// file is: through the JSON reader, then the sim reader. JsonError (ConfigError is the same)
// is the one documented failure; any other exception (a json type_error from an unchecked
// access, say) or a sanitizer report is a finding.
#include <cstddef>
#include <cstdint>
#include <string>

#include "hb/common/json_reader.hpp"
#include "hb/sim/sim_config.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const std::string text(reinterpret_cast<const char*>(data), size);
  try {
    (void)hb::sim::sim_config_from_json(hb::common::parse_json(text, "fuzz.json"), "fuzz.json");
  } catch (const hb::sim::ConfigError&) {
  }
  return 0;
}
