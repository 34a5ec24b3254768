#include "hb/analysis/correct.hpp"

#include <algorithm>
#include <cmath>
#include <cstdlib>
#include <istream>
#include <sstream>
#include <vector>

#include <fmt/format.h>

#include "hb/analysis/document.hpp"
#include "hb/analysis/document_json.hpp"
#include "hb/calib/types.hpp"
#include "hb/common/csv.hpp"
#include "hb/common/errors.hpp"

namespace hb::analysis {

namespace {

// A number as a spreadsheet may write it: where ';' separates fields, ',' is the decimal mark.
bool parse_number(std::string v, char delimiter, double& out, bool& decimal_comma) {
  while (!v.empty() && v.back() == ' ') v.pop_back();
  while (!v.empty() && v.front() == ' ') v.erase(0, 1);
  if (delimiter == ';' && v.find(',') != std::string::npos) {
    std::replace(v.begin(), v.end(), ',', '.');
    decimal_comma = true;
  }
  char* end = nullptr;
  out = std::strtod(v.c_str(), &end);
  return !v.empty() && end == v.c_str() + v.size() && std::isfinite(out);
}

}  // namespace

calib::Calibration calibration_from_document(const nlohmann::json& doc_in, const std::string& file,
                                             const std::string& model_override) {
  const common::Json doc = doc_in;
  const common::JsonReader r(doc, file);
  try {
    if (!r.is_object()) r.fail("must be a JSON object");
    const std::string stored_model = r.has("model") ? r.at("model").string() : "";
    std::string model_name = model_override;
    if (model_name.empty()) {
      if (!r.has("model")) throw common::JsonError(file, "model", "missing (or give --model)");
      model_name = stored_model;
    }
    const auto model = calib::model_from_string(model_name);
    if (!model) r.at("model").fail("unknown model '" + model_name + "'");
    const auto p = r.at("parameters");
    const Mat3 A = stored::read_mat(p.at("A"));
    const Vec3 B0 = stored::read_vec(p.at("B0_nT"));
    const std::string stored = stored_model.empty() ? model_name : stored_model;
    try {
      if (*model == calib::Model::affine) {
        if (stored != "affine")
          throw common::JsonError(
              file, "model",
              "an affine correction needs an affine calibration, not '" + stored + "'");
        return calib::Calibration::affine(B0, A);
      }
      if (stored == "affine")
        throw common::JsonError(file, "model",
                                "an affine calibration cannot be applied as '" + model_name + "'");
      if (const auto b_ij = p.get("b_ij_nT"))
        return calib::Calibration::from_b_ij(*model, B0, stored::read_mat(*b_ij), A);
      return calib::Calibration(*model, B0, stored::read_vec(p.at("b_nT")), A);
    } catch (const calib::CalibError& e) {  // a singular or non-finite A: a bad document
      throw common::JsonError(file, "parameters", e.what());
    }
  } catch (const common::JsonError& e) {
    throw common::InputError(e.what());
  }
}

CorrectionBudget correction_budget_from_document(const nlohmann::json& doc_in,
                                                 const std::string& file) {
  const common::Json doc = doc_in;
  const common::JsonReader r(doc, file);
  CorrectionBudget b;
  try {
    if (!r.is_object() || !r.has("uncertainty_budget") || !r.has("repeatability") ||
        !r.has("noise"))
      throw common::JsonError(file, "uncertainty_budget",
                              "missing: this calibration document has no uncertainty budget (a "
                              "hand-written one, or from an older bench), which "
                              "--with-uncertainty needs");
    FitSummary f = FitSummary::from_json(doc_in, file);
    for (const auto& s : f.budget) {
      calib::CovarianceComponent c;
      c.source = s.source;
      c.type = s.type.front();
      c.dof = s.dof.value_or(calib::kInfiniteDof);
      c.covariance = s.covariance;
      c.undetermined = s.undetermined;
      c.group = s.group;
      b.components.push_back(c);
    }
    // One reading: the sample noise, not a dwell's sem.
    b.reading.noise_var_nT2 = f.noise->sample_sd_nT.cwiseAbs2();
    b.reading.noise_dof = std::max(1.0, f.noise->dof);
    if (f.repeatability->sd_nT)
      b.reading.repeatability_var_nT2 = f.repeatability->sd_nT->cwiseAbs2();
    b.reading.repeatability_dof = f.repeatability->dof.value_or(calib::kInfiniteDof);
    if (f.repeatability->dof) b.reading.repeatability_group = calib::kSessionSpreadGroup;
  } catch (const common::JsonError& e) {
    throw common::InputError(e.what());
  }
  return b;
}

std::string correct_csv(std::istream& in, const std::string& in_name, const calib::Calibration& cal,
                        const CorrectionBudget* budget) {
  const common::CsvTable table = common::read_csv(in, in_name);
  int col[3] = {-1, -1, -1};
  static const char* kNames[] = {"x_nT", "y_nT", "z_nT"};
  for (std::size_t i = 0; i < table.header.size(); ++i)
    for (int k = 0; k < 3; ++k)
      if (table.header[i] == kNames[k]) col[k] = static_cast<int>(i);
  for (int k = 0; k < 3; ++k)
    if (col[k] < 0)
      throw common::InputError(in_name + ": line 1: no column '" + kNames[k] + "' (columns: " +
                               [&] {
                                 std::string names;
                                 for (const auto& h : table.header)
                                   names += (names.empty() ? "" : ", ") + h;
                                 return names;
                               }() +
                               ")");
  std::vector<std::vector<std::string>> rows;
  std::vector<std::size_t> appended_from;  // where each row's added numbers start
  bool decimal_comma = false;
  for (const auto& row : table.rows) {
    if (row.fields.size() == 1 && row.fields[0].empty()) continue;
    calib::Vec3 W;
    for (int k = 0; k < 3; ++k) {
      const auto idx = static_cast<std::size_t>(col[k]);
      if (idx >= row.fields.size())
        throw common::InputError(
            fmt::format("{}: line {}: missing column '{}'", in_name, row.line, kNames[k]));
      if (!parse_number(row.fields[idx], table.delimiter, W[k], decimal_comma))
        throw common::InputError(fmt::format("{}: line {}: {}: '{}' is not a number", in_name,
                                             row.line, kNames[k], row.fields[idx]));
    }
    const auto B = cal.correct(W);
    std::vector<std::string> fields = row.fields;
    for (int k = 0; k < 3; ++k) fields.push_back(fmt::format("{:.3f}", B[k]));
    if (budget)
      for (const auto& u :
           calib::correction_uncertainty(cal, budget->components, W, budget->reading))
        fields.push_back(u.determined() ? fmt::format("{:.3f}", u.U) : std::string());
    appended_from.push_back(row.fields.size());
    rows.push_back(std::move(fields));
  }
  // The output as the input was written: its separator, decimal mark, line ends and BOM.
  std::string out = table.byte_order_mark ? "\xEF\xBB\xBF" : "";
  std::vector<std::string> header = table.header;
  for (const char* c : {"x_corr_nT", "y_corr_nT", "z_corr_nT"}) header.emplace_back(c);
  if (budget)
    for (const char* c : {"x_U_nT", "y_U_nT", "z_U_nT"}) header.emplace_back(c);
  out += common::csv_record(header, table.delimiter, table.line_end);
  for (std::size_t r = 0; r < rows.size(); ++r) {
    auto& fields = rows[r];
    if (decimal_comma)
      for (std::size_t k = appended_from[r]; k < fields.size(); ++k)
        std::replace(fields[k].begin(), fields[k].end(), '.', ',');
    out += common::csv_record(fields, table.delimiter, table.line_end);
  }
  return out;
}

}  // namespace hb::analysis
