#pragma once
// Vectors and matrices as JSON arrays, in every document the bench writes and reads back
// (stored fits and validations, calibration documents). Internal to the bench library.
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "hb/bench/report.hpp"
#include "hb/common/json_reader.hpp"

namespace hb::bench::detail {

nlohmann::json vec_json(const Vec3& v);
nlohmann::json mat_json(const Mat3& m);
Vec3 read_vec(const common::JsonReader& j);
Mat3 read_mat(const common::JsonReader& j);
Vec3 to_eigen(const db::Vec3& v);
// null (a figure not determined) reads as NaN.
double read_number_or_nan(const common::JsonReader& j);
Vec3 read_vec_or_nan(const common::JsonReader& j);
Mat3 read_mat_or_nan(const common::JsonReader& j);

nlohmann::json figures_json(const ParameterFigures& f);
ParameterFigures read_figures(const common::JsonReader& j);

nlohmann::json validation_rows_json(const std::vector<ValidationRow>& rows);
std::vector<ValidationRow> validation_rows_from_json(const nlohmann::json& j,
                                                     const std::string& where);

}  // namespace hb::bench::detail
