#pragma once
// Applying a calibration afterwards, as its user does: to readings in a CSV file.
#include <iosfwd>
#include <optional>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "hb/analysis/document.hpp"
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

// What a reading may be: within ± the full scale of the document's sensor, from the sensor
// catalog (the HMR2300's ±200 000 nT when the document names none, or one the bench does not
// know). A reading beyond it is no reading the sensor can give.
double reading_range_nT(const nlohmann::json& doc);

// Where the document's calibration holds (its `validity`); none for a document without one
// (written by hand, or by an older bench). InputError naming the file when it is malformed.
std::optional<Validity> validity_from_document(const nlohmann::json& doc, const std::string& file);

// A thermal calibration applied at each reading's temperature: the CSV column that holds the
// sensor's temperature in °C, and the document's temperature model about the temperature its
// parameters were measured at. InputError naming the file when the document has no model.
struct TemperatureCorrection {
  std::string column;
  Tempco tempco;
  double parameters_C = 20.0;
  // The document's calibration moved to T: B0 + o·(T − parameters_C), row i of A ×
  // (1 + s_i·1e-6·(T − parameters_C)).
  calib::Calibration at(const calib::Calibration& c, double T_C) const;
};
TemperatureCorrection temperature_correction_from_document(const nlohmann::json& doc,
                                                           const std::string& file,
                                                           const std::string& column);

// Copies a CSV of readings (columns x_nT, y_nT, z_nT) to `out` a row at a time, in memory of
// one row whatever the length, and adds x_corr_nT, y_corr_nT, z_corr_nT, with a budget
// x_U_nT, y_U_nT, z_U_nT: the expanded uncertainty (95 %) of each corrected component of one
// reading taken after a fresh power-up, empty where not determined, and with a validity
// in_calibrated_range: 1 when every corrected component lies in a range the calibration's fit
// dwells spanned (and, with `temperature`, the row's temperature within the plateaus'), else 0.
// With `temperature`, each row is corrected at the temperature of its column. The input's own
// columns go through byte for byte. A reading is a decimal number (no hex, inf or nan) within
// ±`range_nT`; anything else stops it with InputError naming `in_name`, the line and the
// column, its text escaped. Rows before the bad one have been written to `out` by then.
void correct_csv(std::istream& in, const std::string& in_name, std::ostream& out,
                 const calib::Calibration& calibration, const CorrectionBudget* budget,
                 double range_nT, const Validity* validity = nullptr,
                 const TemperatureCorrection* temperature = nullptr);

// The same into a string, readings within the HMR2300's range.
std::string correct_csv(std::istream& in, const std::string& in_name,
                        const calib::Calibration& calibration,
                        const CorrectionBudget* budget = nullptr);

}  // namespace hb::analysis
