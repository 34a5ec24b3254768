#pragma once
// Applying a calibration afterwards, as its user does: to readings in a CSV file.
#include <iosfwd>
#include <string>

#include <nlohmann/json.hpp>

#include "hb/calib/calibration.hpp"

namespace hb::bench {

// Reads a calibration document (as `bench report --format json` writes it, or by hand with
// only "model" and "parameters"); InputError naming the file and the key. `model_override`
// applies another model of the same fit (paper ↔ paper-no-b).
calib::Calibration calibration_from_document(const nlohmann::json& doc, const std::string& file,
                                             const std::string& model_override);

// Copies a CSV of readings (columns x_nT, y_nT, z_nT; others passed through) and adds
// x_corr_nT, y_corr_nT, z_corr_nT. Nothing is written unless every line converts: InputError
// naming `in_name`, the line and the column.
std::string correct_csv(std::istream& in, const std::string& in_name,
                        const calib::Calibration& calibration);

}  // namespace hb::bench
