#pragma once
// Recipe files (spec/recipes.md): parse, validate, expand. Everything wrong with a recipe is
// found here, before any instrument moves.
#include <stdexcept>
#include <string>

#include "hb/sequencer/plan.hpp"

namespace hb::sequencer {

// "recipes/x.json: steps[2].levels_nT.step: must be > 0". file, path and reason separately
// for tests and for callers that format their own message.
class RecipeError : public std::runtime_error {
 public:
  RecipeError(std::string file, std::string json_path, std::string reason)
      : std::runtime_error(file + ": " +
                           (json_path.empty() ? std::string("(document)") : json_path) + ": " +
                           reason),
        file_(std::move(file)),
        json_path_(std::move(json_path)),
        reason_(std::move(reason)) {}
  const std::string& file() const { return file_; }
  const std::string& json_path() const { return json_path_; }
  const std::string& reason() const { return reason_; }

 private:
  std::string file_, json_path_, reason_;
};

// Parses and validates recipe text; `file` is used in errors only. Throws RecipeError.
Plan load_recipe_text(const std::string& text, const std::string& file);
// Reads the file, then load_recipe_text. A missing/unreadable file is a RecipeError too.
Plan load_recipe_file(const std::string& path);
// The text of a recipe file (what a run stores, with its SHA-256).
std::string read_text_file(const std::string& path);

// Rates (samples/s) a sensor model offers; empty when the model is unknown.
std::vector<double> offered_rates_hz(const std::string& sensor_model);

}  // namespace hb::sequencer
