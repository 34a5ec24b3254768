#pragma once
// Recipe files (docs/recipes.md): parse, validate, expand. Everything wrong with a recipe is
// found here, before any instrument moves.
#include <string>

#include "hb/common/json_reader.hpp"
#include "hb/sequencer/plan.hpp"

namespace hb::sequencer {

// "recipes/x.json: steps[2].levels_nT.step: must be > 0": the file, the JSON path and the
// reason, apart for tests and for callers that format their own message.
using RecipeError = common::JsonError;

// Parses and validates recipe text; `file` is used in errors only. Throws RecipeError.
Plan load_recipe_text(const std::string& text, const std::string& file);
// Reads the file, then load_recipe_text. A missing/unreadable file is a RecipeError too.
Plan load_recipe_file(const std::string& path);
// The text of a recipe file (what a run stores, with its SHA-256).
std::string read_text_file(const std::string& path);

}  // namespace hb::sequencer
