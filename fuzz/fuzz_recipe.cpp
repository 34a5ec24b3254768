// Recipe loader on arbitrary text. RecipeError is the loader's one documented
// failure; anything else escaping, or a sanitizer report, is a finding.
#include <cstddef>
#include <cstdint>
#include <string>

#include "hb/sequencer/recipe.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const std::string text(reinterpret_cast<const char*>(data), size);
  try {
    const hb::sequencer::Plan plan = hb::sequencer::load_recipe_text(text, "fuzz.json");
    // A valid plan must also survive what a run computes from it before it starts.
    (void)plan.total_samples();
    (void)plan.estimated_lab_time_s();
  } catch (const hb::sequencer::RecipeError&) {
  }
  return 0;
}
