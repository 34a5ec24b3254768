#include "wording.hpp"

#include "hb/report/verdict.hpp"

#include <algorithm>
#include <cctype>
#include <cmath>
#include <map>
#include <utility>

#include <fmt/format.h>

#include "numbers.hpp"

namespace hb::report::wording {

using numbers::num;
using numbers::vec;

std::string title(const Report& r) {
  if (r.certificate) return "Calibration certificate";
  return r.run.purpose == "check" ? "Check report" : "Calibration report";
}

std::string simulated_notice() {
  return std::string(kSimulated) +
         ": made on the simulated bench. The coil system and the sensor were simulated: every "
         "reading was computed from a model, none was measured. This is no calibration of a real "
         "sensor.";
}

namespace {

// A supply cage's fields rest on its coil-system calibration, and that on the reference
// magnetometer's certificate: both named, so a recall of either finds this certificate.
std::string coil_traceability(const analysis::StationProfile& st) {
  if (!st.coil_calibration) return "";
  std::string s = "; fields set through the coil-system calibration " + *st.coil_calibration;
  if (st.reference_magnetometer)
    s += ", made with the reference magnetometer of certificate " +
         st.reference_magnetometer->certificate + " (due " + st.reference_magnetometer->due + ")";
  return s;
}

}  // namespace
std::string status_mark(const Report& r) {
  if (!r.certificate) return "";
  if (r.certificate->draft()) return "DRAFT";
  if (r.certificate->superseded_by) return "SUPERSEDED";
  return "";
}

std::string status_notice(const Report& r) {
  if (!r.certificate) return "";
  const CertificateInfo& c = *r.certificate;
  std::string replaces =
      c.amends ? fmt::format("Amended certificate: replaces certificate {}{}.", *c.amends,
                             c.amend_reason.empty() ? "" : " (" + c.amend_reason + ")")
               : "";
  if (c.draft())
    return fmt::format(
        "DRAFT: awaiting approval, not issued. This certificate is not valid until "
        "a named person of the laboratory approves it.{}",
        replaces.empty() ? "" : " " + replaces);
  if (c.superseded_by)
    return fmt::format(
        "SUPERSEDED: replaced by certificate {}. This certificate is no longer "
        "valid; use certificate {}.",
        *c.superseded_by, *c.superseded_by);
  return replaces;
}

// A thermal run's temperature model, each coefficient with its U (95 %).
std::string tempco_text(const Report& r) {
  const analysis::Tempco& t = *r.parameters.tempco;
  static constexpr const char* kAxes[] = {"x", "y", "z"};
  std::string offsets, scales;
  for (int i = 0; i < 3; ++i) {
    offsets += fmt::format("{}{} {} nT/°C", i ? ", " : "", kAxes[i],
                           numbers::plus_minus(t.offset_nT_per_C(i), t.offset_U_nT_per_C(i), 3));
    scales += fmt::format("{}{} {} ppm/°C", i ? ", " : "", kAxes[i],
                          numbers::plus_minus(t.scale_ppm_per_C(i), t.scale_U_ppm_per_C(i), 2));
  }
  std::string text = "offset " + offsets + "; scale " + scales +
                     fmt::format(
                         " (± U, 95 %); linear about T_ref = {} °C over {} plateaus, "
                         "for the sensor at {} to {} °C",
                         num(t.T_ref_C, 1), t.plateaus, num(t.min_C, 1), num(t.max_C, 1));
  if (r.parameters.reference_C)
    text += fmt::format("; the parameters above are those measured at {} °C",
                        num(*r.parameters.reference_C, 1));
  return text;
}

std::string applied_text(const analysis::ValidationRow& row) {
  if (!row.temperature_C) return vec(row.true_nT, 0);
  // A probe a hair below zero reads 0.0 °C, not -0.0.
  const double t = std::abs(*row.temperature_C) < 0.05 ? 0.0 : *row.temperature_C;
  return vec(row.true_nT, 0) + " at " + num(t, 1) + " °C";
}

std::vector<Row> certificate_rows(const Report& r) {
  const RunInfo& run = r.run;
  const analysis::StationProfile& st = r.station;
  std::vector<Row> rows;
  std::string lab = st.lab.name.empty() ? "not configured (the station's lab)" : st.lab.name;
  if (!st.lab.address.empty()) lab += ", " + st.lab.address;
  if (!st.lab.accreditation_id.empty()) lab += "; accreditation " + st.lab.accreditation_id;
  rows.push_back({"Laboratory", lab});
  rows.push_back({"Item", run.magnetometer.model + ", serial " + r.serial + ", firmware " +
                              run.magnetometer.firmware});
  rows.push_back({"Customer", run.customer.empty() ? "-" : run.customer});
  if (r.certificate) {
    rows.push_back({"Date of calibration", r.certificate->calibration_date});
    const CertificateInfo& c = *r.certificate;
    rows.push_back({"Date of issue", c.draft() ? std::string("not issued (draft awaiting approval)")
                                               : c.issued_at.substr(0, 10)});
    std::string status = c.status;
    if (c.superseded_by) status += ", replaced by certificate " + *c.superseded_by;
    rows.push_back({"Status", status});
    if (!c.approved_by.empty())
      rows.push_back({"Approved by", c.approved_by + ", " + c.issued_at.substr(0, 10)});
    if (c.amends)
      rows.push_back({"Amends", "replaces certificate " + *c.amends +
                                    (c.amend_reason.empty() ? "" : ": " + c.amend_reason)});
    if (!r.certificate->recalibration_date.empty())
      rows.push_back({"Recommended recalibration", r.certificate->recalibration_date});
  } else {
    rows.push_back({"Run", fmt::format("{} ({}), {} to {}", run.id, common::to_string(run.status),
                                       run.started, run.ended.value_or("-"))});
  }
  rows.push_back({"Performed by (operator)", run.operator_name.empty() ? "-" : run.operator_name});
  rows.push_back({"Station", (st.name.empty() ? std::string("-") : st.name) +
                                 (st.id.empty() ? "" : " (" + st.id + ")")});
  std::string ref = (st.reference.description.empty() ? "" : st.reference.description + "; ") +
                    "coil controller " + run.coil.model + ", serial " + run.coil.serial +
                    ", firmware " + run.coil.firmware;
  if (!st.reference.certificate.empty())
    ref += "; its calibration certificate " + st.reference.certificate +
           (st.reference.calibrated.empty() ? "" : " of " + st.reference.calibrated) +
           (st.reference.due.empty() ? "" : ", due " + st.reference.due);
  ref += coil_traceability(st);
  rows.push_back({"Reference standard and traceability", ref});
  rows.push_back({"Conditions", environment_text(r)});
  if (const auto& v = r.parameters.validity)
    rows.push_back({"Calibrated range",
                    "fields of " + v->text() +
                        (r.parameters.b_ij_nT
                             ? "; the correction subtracts every b in full, so a field near zero "
                               "on an axis, and any outside these ranges, is not covered"
                             : "; fields outside these ranges are not covered")});
  if (r.parameters.tempco) rows.push_back({"Temperature coefficients", tempco_text(r)});
  rows.push_back({"Method", std::string(kMethodReference) + ". Recipe " + run.recipe +
                                " (SHA-256 " + run.recipe_sha256 + "), model " + r.model + "."});
  rows.push_back({"Software", "helmholtz-bench " + run.software_version});
  return rows;
}

std::string uncertainty_label(const analysis::FitSummary& p, Of of) {
  if (!p.expanded) return "± 1σ (standard uncertainty)";
  // The range of the coverage factors of the figures shown, finite ones only (a figure not
  // determined says so in place).
  double lo = HUGE_VAL, hi = -HUGE_VAL;
  auto take = [&](double v) {
    if (std::isfinite(v)) lo = std::min(lo, v), hi = std::max(hi, v);
  };
  if (p.coverage_factors) {
    const auto& k = *p.coverage_factors;
    for (int i = 0; i < 3; ++i) {
      if (of == Of::parameters) {
        take(k.B0_nT[i]);
        take(k.b_nT[i]);
        for (int j = 0; j < 3; ++j) take(k.A(i, j));
      } else if (of == Of::cross_terms) {
        for (int j = 0; j < 3; ++j) take(k.b_ij_nT(i, j));
      } else if (k.decomposition) {
        take(k.decomposition->scale[i]);
        take(k.decomposition->non_orthogonality_deg[i]);
        take(k.decomposition->misalignment_deg[i]);
      }
    }
  }
  if (lo > hi) return "± U (95 %)";
  return num(lo, 2) == num(hi, 2) ? fmt::format("± U (95 %, k = {})", num(lo, 2))
                                  : fmt::format("± U (95 %, k = {} to {})", num(lo, 2), num(hi, 2));
}

analysis::ParameterFigures shown_uncertainty(const analysis::FitSummary& p) {
  if (p.expanded) return *p.expanded;
  return {p.B0_sigma_nT, p.b_sigma_nT, p.b_ij_sigma_nT, p.A_sigma, p.decomposition_sigma};
}

namespace {

constexpr const char* kAxis[] = {"x", "y", "z"};

std::string value_u(double v, double u, int decimals) {
  return numbers::plus_minus(v, u, decimals);
}

}  // namespace

Table results_table(const Report& r) {
  const analysis::FitSummary& p = r.parameters;
  const bool affine = r.model == "affine";
  const auto u = shown_uncertainty(p);
  Table rows{{"parameter, " + uncertainty_label(p), "x", "y", "z"}};
  auto row = [&](std::string name, auto value, auto unc, int decimals) {
    std::vector<std::string> cells{std::move(name)};
    for (int i = 0; i < 3; ++i) cells.push_back(value_u(value(i), unc(i), decimals));
    rows.push_back(cells);
  };
  row(
      affine ? "offset o (nT)" : "B0 (nT)", [&](int i) { return p.B0_nT[i]; },
      [&](int i) { return u.B0_nT[i]; }, 2);
  if (!affine)
    row(
        "b (nT)", [&](int i) { return p.b_nT[i]; }, [&](int i) { return u.b_nT[i]; }, 2);
  for (int k = 0; k < 3; ++k)
    row(
        fmt::format("A, row {}", kAxis[k]), [&](int i) { return p.A(k, i); },
        [&](int i) { return u.A(k, i); }, 5);
  return rows;
}

std::string coverage_text(const analysis::FitSummary& p) {
  if (!p.coverage_factors) return "";
  const auto& k = *p.coverage_factors;
  return fmt::format(
      "Coverage factors k (Student's t for the Welch–Satterthwaite degrees of freedom): B0 {}; "
      "b {}; A from {} to {}. cond(A) = {}.",
      vec(k.B0_nT, 2), vec(k.b_nT, 2), num(k.A.minCoeff(), 2), num(k.A.maxCoeff(), 2),
      num(p.cond_A, 4));
}

Table cross_terms_table(const Report& r) {
  const analysis::FitSummary& p = r.parameters;
  if (!p.b_ij_nT || r.model == "affine") return {};
  const auto u = shown_uncertainty(p);
  Table rows{{"b_ij (nT), " + uncertainty_label(p, Of::cross_terms), "j = x", "j = y", "j = z"}};
  for (int i = 0; i < 3; ++i) {
    std::vector<std::string> cells{fmt::format("output {}", kAxis[i])};
    for (int j = 0; j < 3; ++j) cells.push_back(value_u((*p.b_ij_nT)(i, j), u.b_ij_nT(i, j), 2));
    rows.push_back(cells);
  }
  return rows;
}

Table decomposition_table(const Report& r) {
  const analysis::FitSummary& p = r.parameters;
  if (!p.decomposition) return {};
  const auto& d = *p.decomposition;
  const auto u = shown_uncertainty(p).decomposition;
  const std::string label = u ? ", " + uncertainty_label(p, Of::decomposition) : "";
  auto cell = [&](const Vec3& v, const Vec3* unc, int i, int decimals) {
    return unc ? value_u(v[i], (*unc)[i], decimals) : num(v[i], decimals);
  };
  static constexpr const char* kPair[] = {"x (pair yz)", "y (pair zx)", "z (pair xy)"};
  Table rows{{"axis" + label, "scale", "non-orthogonality (°)", "misalignment (°)"}};
  for (int i = 0; i < 3; ++i)
    rows.push_back({kPair[i], cell(d.scale, u ? &u->scale : nullptr, i, 5),
                    cell(d.non_orthogonality_deg, u ? &u->non_orthogonality_deg : nullptr, i, 4),
                    cell(d.misalignment_deg, u ? &u->misalignment_deg : nullptr, i, 4)});
  return rows;
}

Table comparison_table(const Report& r) {
  Table rows{{"model", "validation RMS (nT)", "leave-one-out (nT)", "largest per-axis error (nT)",
              "result"}};
  for (const auto& c : r.comparison) {
    if (!c.validation) continue;
    rows.push_back({c.model + (c.recommended ? " (recommended)" : ""),
                    c.validation_rms_nT ? num(*c.validation_rms_nT, 1) : "n/d",
                    c.loo_cv_rms_nT ? num(*c.loo_cv_rms_nT, 1) : "n/d",
                    num(c.validation->max_axis_error_nT, 1),
                    std::string(verdict_word(decision_verdict(c.validation->decision)))});
  }
  return rows;
}

std::string repeatability_text(const analysis::FitSummary& p) {
  if (!p.repeatability) return "";
  const auto& r = *p.repeatability;
  if (!r.sd_nT)
    return "Power-up repeatability: not determined (fewer than two zero-field sessions, and the "
           "station gives no figure).";
  const std::string from = r.source == "zero-field sessions"
                               ? fmt::format("from the spread of the {} zero-field sessions{}",
                                             p.session_means_nT.size(),
                                             r.dof ? fmt::format(", {:.0f} degree{} of freedom",
                                                                 *r.dof, *r.dof == 1.0 ? "" : "s")
                                                   : "")
                               : "the station's figure, not measured in this run";
  return fmt::format(
      "Power-up repeatability (1σ of the offset the sensor takes at each power-up): {} nT, {}. "
      "A reading taken after a fresh power-up carries it whatever the calibration.",
      vec(*r.sd_nT, 2), from);
}

std::string reading_uncertainty_text(const Report& r) {
  if (r.reading_uncertainty.empty()) return "";
  const bool affine = r.model == "affine", no_b = r.model == "paper-no-b";
  const std::string formula = affine ? "B̂ = A⁻¹(W − o)"
                              : no_b ? "B̂ = A⁻¹(W − B0)"
                                     : "B̂ = A⁻¹(W − B0 − b)";
  const std::string parameters = affine ? "o and A" : no_b ? "B0 and A" : "B0, b_ij and A";
  std::string out = fmt::format(
      "A reading W corrected with this calibration, {}, "
      "carries the uncertainty of the parameters, propagated through that formula (its "
      "derivatives in {}; the part from A grows with the field), and two terms of "
      "the reading itself, in the sensor's axes and through A⁻¹: the sensor's sample noise and "
      "its power-up repeatability. Combined, with k from Student's t for the Welch–Satterthwaite "
      "degrees of freedom, they give the expanded uncertainty U (95 %) of each component of one "
      "reading taken after a fresh power-up. `bench correct --with-uncertainty` computes it for "
      "every reading it corrects.",
      formula, parameters);
  std::string examples;
  for (const auto& u : r.reading_uncertainty)
    examples += fmt::format(
        "{}{}: U = {}", examples.empty() ? "" : "; ",
        u.field_nT.isZero(0.0) ? "at zero field" : "at the field " + vec(u.field_nT, 0) + " nT",
        u.U_nT ? vec(*u.U_nT, 1) + " nT" : "not determined");
  return out + " For example " + examples + ".";
}

namespace {

// The words a person reads for a diagnostic's code; codes stay in the JSON document.
std::string kind_words(const std::string& code) {
  static const std::map<std::string, std::string> kWords = {
      {"lack_of_fit", "Lack of fit"},
      {"hysteresis", "Hysteresis or drift"},
      {"not_determined", "Uncertainty not determined"},
      {"no_zero_field", "No zero-field session"},
      {"single_session", "One zero-field session"},
      {"sweep_without_session_zero", "Sweep without a zero-field reference"},
      {"zero_sem", "Constant readings"},
      {"saturation", "Saturation"},
  };
  if (const auto it = kWords.find(code); it != kWords.end()) return it->second;
  std::string words = code;
  std::replace(words.begin(), words.end(), '_', ' ');
  if (!words.empty())
    words[0] = static_cast<char>(std::toupper(static_cast<unsigned char>(words[0])));
  return words;
}

void replace_all(std::string& s, const std::string& from, const std::string& to) {
  for (std::string::size_type at = 0; (at = s.find(from, at)) != std::string::npos; at += to.size())
    s.replace(at, from.size(), to);
}

}  // namespace

std::string diagnostic_text(const analysis::Diagnostic& d) {
  std::string message = d.message;
  // The analysis's shorthand, which the JSON keeps, in the words and signs of a certificate.
  for (const auto& [from, to] :
       std::vector<std::pair<std::string, std::string>>{{"sqrt(chi2/dof)", "√(χ²/ν)"},
                                                        {"chi2", "χ²"},
                                                        {" dof", " degrees of freedom"},
                                                        {"(no sem)", "(no standard error)"}})
    replace_all(message, from, to);
  return kind_words(d.code) + (d.step ? fmt::format(" (step {})", *d.step) : std::string()) + ": " +
         message;
}

std::string model_comparison_text(const Report& r) {
  std::string out =
      "Leave-one-out: the RMS error with which a model's fit predicts each fit dwell left out of "
      "it, a test of how well the model describes the dwells it was fitted to. Validation RMS: "
      "the RMS error of the corrected field at the validation vectors, over their axes.";
  double lo = HUGE_VAL, hi = -HUGE_VAL;
  std::size_t n = 0;
  for (const auto& c : r.comparison)
    if (c.loo_cv_rms_nT && std::isfinite(*c.loo_cv_rms_nT)) {
      lo = std::min(lo, *c.loo_cv_rms_nT);
      hi = std::max(hi, *c.loo_cv_rms_nT);
      ++n;
    }
  // Within 10 % of one another, the leave-one-out errors do not rank the models.
  if (n > 1 && hi <= lo / 0.9)
    out +=
        " Here the leave-one-out errors agree, and they cannot separate the models: the fit "
        "dwells excite one axis at a time, where the b term is a constant shift along each "
        "sweep that the lines' intercepts (and the affine model's offset) take up, so every "
        "model describes those dwells equally well. The models differ where several axes carry "
        "a field at once, as at the validation vectors: their validation RMS error is what "
        "separates them.";
  return out;
}

}  // namespace hb::report::wording
