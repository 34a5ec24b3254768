#pragma once
// Applying a calibration afterwards, as its user does: to readings in a CSV file.
#include <iosfwd>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "hb/calib/calibration.hpp"
#include "hb/calib/uncertainty.hpp"

namespace hb::analysis {

// Reads a calibration document (as `bench report --format json` writes it, or by hand with
// only "model" and "parameters"); InputError naming the file and the key. `model_override`
// applies another model of the same fit (paper ↔ paper-no-b).
calib::Calibration calibration_from_document(const nlohmann::json& doc, const std::string& file,
                                             const std::string& model_override);

// What a document says about the uncertainty of a corrected reading: its budget, the power-up
// repeatability and the sample noise of one reading (docs/calibration.md). InputError naming
// the file when the document has none (one written by hand, or by an older bench).
struct CorrectionBudget {
  std::vector<calib::CovarianceComponent> components;
  calib::ReadingTerms reading;
};
CorrectionBudget correction_budget_from_document(const nlohmann::json& doc,
                                                 const std::string& file);

// Copies a CSV of readings (columns x_nT, y_nT, z_nT; others passed through) and adds
// x_corr_nT, y_corr_nT, z_corr_nT, and with a budget x_U_nT, y_U_nT, z_U_nT: the expanded
// uncertainty (95 %) of each corrected component of one reading taken after a fresh power-up,
// empty where not determined. Nothing is written unless every line converts: InputError
// naming `in_name`, the line and the column.
std::string correct_csv(std::istream& in, const std::string& in_name,
                        const calib::Calibration& calibration,
                        const CorrectionBudget* budget = nullptr);

}  // namespace hb::analysis
