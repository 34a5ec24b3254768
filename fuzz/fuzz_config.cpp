// The "sim" object of the bench configuration on arbitrary text. Text the JSON
// parser refuses (a syntax error, or out_of_range 406 for a number beyond double) and
// ConfigError are the documented failures; any other exception (a json type_error from an
// unchecked access, say) or a sanitizer report is a finding.
#include <cstddef>
#include <cstdint>
#include <string_view>

#include <nlohmann/json.hpp>

#include "hb/sim/sim_config.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const std::string_view text(reinterpret_cast<const char*>(data), size);
  nlohmann::json j;
  try {
    j = nlohmann::json::parse(text);
  } catch (const nlohmann::json::parse_error&) {
    return 0;
  } catch (const nlohmann::json::out_of_range&) {
    return 0;
  }
  try {
    (void)hb::sim::sim_config_from_json(j, "fuzz.json");
  } catch (const hb::sim::ConfigError&) {
  }
  return 0;
}
