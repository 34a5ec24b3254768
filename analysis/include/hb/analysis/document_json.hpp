#pragma once
// The calibration document's pieces as JSON: vectors and matrices as arrays, figures, validation
// rows; what the analysis stores with every fit and validation, what the reports and the
// correction read back.
#include <array>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "hb/analysis/document.hpp"
#include "hb/common/json_reader.hpp"

namespace hb::analysis::stored {

nlohmann::json vec_json(const Vec3& v);
nlohmann::json mat_json(const Mat3& m);
Vec3 read_vec(const common::JsonReader& j);
Mat3 read_mat(const common::JsonReader& j);
// null (a figure not determined) reads as NaN.
double read_number_or_nan(const common::JsonReader& j);
Vec3 read_vec_or_nan(const common::JsonReader& j);
Mat3 read_mat_or_nan(const common::JsonReader& j);

nlohmann::json figures_json(const ParameterFigures& f);
ParameterFigures read_figures(const common::JsonReader& j);

nlohmann::json validation_rows_json(const std::vector<ValidationRow>& rows);
std::vector<ValidationRow> validation_rows_from_json(const nlohmann::json& j,
                                                     const std::string& where);

}  // namespace hb::analysis::stored
