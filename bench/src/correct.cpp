#include "hb/bench/correct.hpp"

#include <algorithm>
#include <cmath>
#include <cstdlib>
#include <istream>
#include <sstream>
#include <vector>

#include <fmt/format.h>

#include "hb/bench/errors.hpp"
#include "hb/bench/report.hpp"
#include "hb/calib/types.hpp"
#include "stored_json.hpp"

namespace hb::bench {

namespace {

// RFC 4180 fields: quoted fields may hold commas and doubled quotes. Fields are kept as
// written (quotes included) so passed-through columns come out byte for byte.
std::vector<std::string> split_csv(const std::string& line) {
  std::vector<std::string> out;
  std::string field;
  bool quoted = false;
  for (char c : line) {
    if (c == '"') quoted = !quoted;
    if (c == ',' && !quoted) {
      out.push_back(field);
      field.clear();
    } else {
      field += c;
    }
  }
  out.push_back(field);
  return out;
}

std::string unquote(std::string s) {
  while (!s.empty() && (s.back() == ' ' || s.back() == '\r')) s.pop_back();
  std::size_t b = 0;
  while (b < s.size() && s[b] == ' ') ++b;
  s = s.substr(b);
  if (s.size() >= 2 && s.front() == '"' && s.back() == '"') s = s.substr(1, s.size() - 2);
  return s;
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
    const Mat3 A = detail::read_mat(p.at("A"));
    const Vec3 B0 = detail::read_vec(p.at("B0_nT"));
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
        return calib::Calibration::from_b_ij(*model, B0, detail::read_mat(*b_ij), A);
      return calib::Calibration(*model, B0, detail::read_vec(p.at("b_nT")), A);
    } catch (const calib::CalibError& e) {  // a singular or non-finite A: a bad document
      throw common::JsonError(file, "parameters", e.what());
    }
  } catch (const common::JsonError& e) {
    throw InputError(e.what());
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
      b.components.push_back(c);
    }
    // One reading: the sample noise, not a dwell's sem.
    b.reading.noise_var_nT2 = f.noise->sample_sd_nT.cwiseAbs2();
    b.reading.noise_dof = std::max(1.0, f.noise->dof);
    if (f.repeatability->sd_nT)
      b.reading.repeatability_var_nT2 = f.repeatability->sd_nT->cwiseAbs2();
    b.reading.repeatability_dof = f.repeatability->dof.value_or(calib::kInfiniteDof);
  } catch (const common::JsonError& e) {
    throw InputError(e.what());
  }
  return b;
}

std::string correct_csv(std::istream& in, const std::string& in_name, const calib::Calibration& cal,
                        const CorrectionBudget* budget) {
  std::ostringstream out;
  std::string line;
  if (!std::getline(in, line)) throw InputError(in_name + ": empty input, expected a CSV header");
  if (!line.empty() && line.back() == '\r') line.pop_back();
  const auto header = split_csv(line);
  int col[3] = {-1, -1, -1};
  static const char* kNames[] = {"x_nT", "y_nT", "z_nT"};
  for (std::size_t i = 0; i < header.size(); ++i)
    for (int k = 0; k < 3; ++k)
      if (unquote(header[i]) == kNames[k]) col[k] = static_cast<int>(i);
  for (int k = 0; k < 3; ++k)
    if (col[k] < 0) throw InputError(in_name + ": line 1: no column '" + kNames[k] + "'");
  out << line << ",x_corr_nT,y_corr_nT,z_corr_nT" << (budget ? ",x_U_nT,y_U_nT,z_U_nT" : "")
      << "\n";
  int line_no = 1;
  while (std::getline(in, line)) {
    ++line_no;
    if (!line.empty() && line.back() == '\r') line.pop_back();
    if (line.empty()) continue;
    const auto fields = split_csv(line);
    calib::Vec3 W;
    for (int k = 0; k < 3; ++k) {
      const auto idx = static_cast<std::size_t>(col[k]);
      if (idx >= fields.size())
        throw InputError(
            fmt::format("{}: line {}: missing column '{}'", in_name, line_no, kNames[k]));
      const std::string v = unquote(fields[idx]);
      char* end = nullptr;
      W[k] = std::strtod(v.c_str(), &end);
      if (v.empty() || end != v.c_str() + v.size() || !std::isfinite(W[k]))
        throw InputError(
            fmt::format("{}: line {}: {}: '{}' is not a number", in_name, line_no, kNames[k], v));
    }
    const auto B = cal.correct(W);
    out << line << fmt::format(",{:.3f},{:.3f},{:.3f}", B[0], B[1], B[2]);
    if (budget)
      for (const auto& u :
           calib::correction_uncertainty(cal, budget->components, W, budget->reading))
        out << (u.determined() ? fmt::format(",{:.3f}", u.U) : std::string(","));
    out << "\n";
  }
  return out.str();
}

}  // namespace hb::bench
