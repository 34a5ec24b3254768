#include "hb/analysis/correct.hpp"

#include <algorithm>
#include <charconv>
#include <cmath>
#include <istream>
#include <ostream>
#include <sstream>
#include <string_view>
#include <system_error>
#include <vector>

#include <fmt/format.h>

#include "hb/analysis/document.hpp"
#include "hb/analysis/document_json.hpp"
#include "hb/calib/types.hpp"
#include "hb/common/csv.hpp"
#include "hb/common/errors.hpp"
#include "hb/common/text.hpp"
#include "hb/instruments/sensor_catalog.hpp"

namespace hb::analysis {

namespace {

// A reading as a spreadsheet writes it: decimal digits, one decimal mark, an exponent; where
// ';' separates fields, ',' is the decimal mark. strtod would also read hex ("0x10" as 16),
// "inf", "nan" and the locale's decimal mark, so the text is checked first and read with
// from_chars. Spaces around the number are not part of it.
enum class Reading { ok, not_decimal, out_of_range };

Reading parse_reading(std::string_view v, char delimiter, double& out, bool& decimal_comma) {
  while (!v.empty() && v.back() == ' ') v.remove_suffix(1);
  while (!v.empty() && v.front() == ' ') v.remove_prefix(1);
  std::string text(v);
  std::size_t i = 0, digits = 0;
  auto run_of_digits = [&] {
    std::size_t n = 0;
    for (; i < text.size() && text[i] >= '0' && text[i] <= '9'; ++i) ++n;
    return n;
  };
  if (i < text.size() && (text[i] == '+' || text[i] == '-')) ++i;
  digits += run_of_digits();
  if (i < text.size() && (text[i] == '.' || (delimiter == ';' && text[i] == ','))) {
    if (text[i] == ',') {
      text[i] = '.';
      decimal_comma = true;
    }
    ++i;
    digits += run_of_digits();
  }
  if (digits == 0) return Reading::not_decimal;
  if (i < text.size() && (text[i] == 'e' || text[i] == 'E')) {
    ++i;
    if (i < text.size() && (text[i] == '+' || text[i] == '-')) ++i;
    if (run_of_digits() == 0) return Reading::not_decimal;
  }
  if (i != text.size()) return Reading::not_decimal;
  // from_chars takes no leading '+'.
  const char* first = text.data() + (text[0] == '+' ? 1 : 0);
  const auto [end, ec] = std::from_chars(first, text.data() + text.size(), out);
  if (ec == std::errc::result_out_of_range || !std::isfinite(out)) return Reading::out_of_range;
  return ec == std::errc() && end == text.data() + text.size() ? Reading::ok : Reading::not_decimal;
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

double reading_range_nT(const nlohmann::json& doc) {
  // Where `bench report --format json` names the sensor; a document written by hand does not.
  const nlohmann::json::json_pointer at("/run/instruments/magnetometer/model");
  if (doc.is_object() && doc.contains(at) && doc.at(at).is_string())
    if (const auto* facts = instruments::find_sensor_model(doc.at(at).get<std::string>()))
      return facts->full_scale_nT();
  return instruments::kHmr2300.full_scale_nT();
}

std::optional<Validity> validity_from_document(const nlohmann::json& doc_in,
                                               const std::string& file) {
  const common::Json doc = doc_in;
  const common::JsonReader r(doc, file);
  try {
    if (!r.is_object() || !r.has("validity")) return std::nullopt;
    return Validity::from_json(r.at("validity"));
  } catch (const common::JsonError& e) {
    throw common::InputError(e.what());
  }
}

calib::Calibration TemperatureCorrection::at(const calib::Calibration& c, double T_C) const {
  const double dT = T_C - parameters_C;
  calib::Mat3 A = c.A();
  for (int i = 0; i < 3; ++i) A.row(i) *= 1.0 + tempco.scale_ppm_per_C(i) * 1e-6 * dT;
  const calib::Vec3 B0 = c.B0_nT() + tempco.offset_nT_per_C * dT;
  if (c.model() == calib::Model::affine) return calib::Calibration::affine(B0, A);
  if (c.b_ij_nT()) return calib::Calibration::from_b_ij(c.model(), B0, *c.b_ij_nT(), A);
  return calib::Calibration(c.model(), B0, c.b_nT(), A);
}

TemperatureCorrection temperature_correction_from_document(const nlohmann::json& doc,
                                                           const std::string& file,
                                                           const std::string& column) {
  FitSummary f;
  try {
    f = FitSummary::from_json(doc, file);
  } catch (const common::JsonError& e) {
    throw common::InputError(e.what());
  }
  if (!f.tempco)
    throw common::InputError(file +
                             ": no temperature model (parameters.tempco): --temperature-column "
                             "needs the document of a thermal calibration");
  return {column, *f.tempco, f.reference_C.value_or(f.tempco->T_ref_C)};
}

void correct_csv(std::istream& in, const std::string& in_name, std::ostream& out,
                 const calib::Calibration& cal, const CorrectionBudget* budget, double range_nT,
                 const Validity* validity, const TemperatureCorrection* temperature) {
  common::CsvReader csv(in, in_name);
  const auto& header = csv.header().fields;
  std::size_t col[3] = {0, 0, 0};
  static const char* kNames[] = {"x_nT", "y_nT", "z_nT"};
  for (int k = 0; k < 3; ++k) {
    const auto it = std::find(header.begin(), header.end(), kNames[k]);
    if (it == header.end()) {
      std::string names;
      for (const auto& h : header) names += (names.empty() ? "" : ", ") + common::printable(h, 40);
      throw common::InputError(fmt::format("{}: line 1: no column '{}' (columns: {})", in_name,
                                           kNames[k], common::printable(names, 400)));
    }
    col[k] = static_cast<std::size_t>(it - header.begin());
  }
  std::size_t t_col = 0;
  if (temperature) {
    const auto it = std::find(header.begin(), header.end(), temperature->column);
    if (it == header.end())
      throw common::InputError(fmt::format("{}: line 1: no column '{}' (--temperature-column)",
                                           in_name, common::printable(temperature->column, 40)));
    t_col = static_cast<std::size_t>(it - header.begin());
  }
  // The columns added, after the input's own, which go through byte for byte as they were.
  std::vector<std::string> added{"x_corr_nT", "y_corr_nT", "z_corr_nT"};
  if (budget)
    for (const char* c : {"x_U_nT", "y_U_nT", "z_U_nT"}) added.emplace_back(c);
  if (validity) added.emplace_back("in_calibrated_range");
  const char delimiter = csv.delimiter();
  const std::string& line_end = csv.line_end();
  auto write_record = [&](const std::string& raw, std::size_t fields,
                          const std::vector<std::string>& added_fields) {
    out << raw;
    // A row short of the header's fields gets empty ones, so the added columns line up.
    for (std::size_t k = fields; k < header.size(); ++k) out << delimiter;
    out << delimiter << common::csv_record(added_fields, delimiter, line_end);
  };
  if (csv.byte_order_mark()) out << "\xEF\xBB\xBF";
  write_record(csv.header().raw, header.size(), added);

  bool decimal_comma = false;
  common::CsvReader::Record row;
  std::vector<std::string> values;
  while (csv.next(row)) {
    calib::Vec3 W;
    for (int k = 0; k < 3; ++k) {
      if (col[k] >= row.fields.size())
        throw common::InputError(
            fmt::format("{}: line {}: missing column '{}'", in_name, row.line, kNames[k]));
      const std::string& v = row.fields[col[k]];
      const auto what = parse_reading(v, delimiter, W[k], decimal_comma);
      if (what == Reading::ok && std::abs(W[k]) <= range_nT) continue;
      const auto where = fmt::format("{}: line {}: {}: '{}'", in_name, row.line, kNames[k],
                                     common::printable(v, 40));
      if (what == Reading::not_decimal)
        throw common::InputError(where + " is not a decimal number");
      throw common::InputError(
          fmt::format("{} is beyond the sensor's range (±{:.0f} nT)", where, range_nT));
    }
    std::optional<calib::Calibration> at_T;
    double T_C = 0.0;
    if (temperature) {
      const std::string& v = t_col < row.fields.size() ? row.fields[t_col] : std::string();
      // Any decimal within a range no sensor survives: −273..1000 °C.
      if (parse_reading(v, delimiter, T_C, decimal_comma) != Reading::ok || T_C < -273.15 ||
          T_C > 1000.0)
        throw common::InputError(
            fmt::format("{}: line {}: {}: '{}' is not a temperature in °C", in_name, row.line,
                        common::printable(temperature->column, 40), common::printable(v, 40)));
      at_T = temperature->at(cal, T_C);
    }
    const calib::Calibration& c = at_T ? *at_T : cal;
    const auto B = c.correct(W);
    values.clear();
    for (int k = 0; k < 3; ++k) values.push_back(fmt::format("{:.3f}", B[k]));
    if (budget)
      for (const auto& u : calib::correction_uncertainty(c, budget->components, W, budget->reading))
        values.push_back(u.determined() ? fmt::format("{:.3f}", u.U) : std::string());
    if (validity) {
      const bool in_temperature =
          !temperature || !validity->temperature_C ||
          (T_C >= validity->temperature_C->first && T_C <= validity->temperature_C->second);
      values.emplace_back(validity->covers(B) && in_temperature ? "1" : "0");
    }
    // The added numbers take the decimal mark of the readings, from the first written with a
    // comma on.
    if (decimal_comma)
      for (auto& f : values) std::replace(f.begin(), f.end(), '.', ',');
    write_record(row.raw, row.fields.size(), values);
  }
  if (!out) throw common::InputError(in_name + ": the corrected CSV could not be written");
}

std::string correct_csv(std::istream& in, const std::string& in_name, const calib::Calibration& cal,
                        const CorrectionBudget* budget) {
  std::ostringstream out;
  correct_csv(in, in_name, out, cal, budget, instruments::kHmr2300.full_scale_nT());
  return out.str();
}

}  // namespace hb::analysis
