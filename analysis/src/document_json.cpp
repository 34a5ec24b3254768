#include "hb/analysis/document_json.hpp"

#include <algorithm>
#include <cmath>
#include <limits>

#include <fmt/format.h>

#include "hb/calib/names.hpp"
#include "hb/calib/uncertainty.hpp"
#include "hb/common/errors.hpp"

namespace hb::analysis {

namespace stored {

using nlohmann::json;

// A value that is not determined (NaN, or an infinite 1σ) is null, in memory as in the text.
json number_json(double x) { return std::isfinite(x) ? json(x) : json(); }

json vec_json(const Vec3& v) {
  return json::array({number_json(v[0]), number_json(v[1]), number_json(v[2])});
}

json mat_json(const Mat3& m) {
  json rows = json::array();
  for (int i = 0; i < 3; ++i) rows.push_back(vec_json(m.row(i).transpose()));
  return rows;
}

Vec3 read_vec(const common::JsonReader& j) {
  const auto v = j.vec3();
  return {v[0], v[1], v[2]};
}

Mat3 read_mat(const common::JsonReader& j) {
  const auto a = j.mat3();
  Mat3 m;
  for (int i = 0; i < 3; ++i)
    for (int k = 0; k < 3; ++k)
      m(i, k) = a[static_cast<std::size_t>(i)][static_cast<std::size_t>(k)];
  return m;
}

// A figure that was not determined is NaN in memory and null in JSON (which is what
// nlohmann writes for NaN and ±inf); read back as NaN.
double read_number_or_nan(const common::JsonReader& j) {
  return j.json().is_null() ? std::numeric_limits<double>::quiet_NaN() : j.number();
}

Vec3 read_vec_or_nan(const common::JsonReader& j) {
  j.array(false);
  Vec3 v;
  for (std::size_t i = 0; i < 3; ++i) v[static_cast<Eigen::Index>(i)] = read_number_or_nan(j[i]);
  return v;
}

Mat3 read_mat_or_nan(const common::JsonReader& j) {
  j.array(false);
  Mat3 m;
  for (std::size_t i = 0; i < 3; ++i) {
    const Vec3 row = read_vec_or_nan(j[i]);
    m.row(static_cast<Eigen::Index>(i)) = row.transpose();
  }
  return m;
}

json validation_rows_json(const std::vector<ValidationRow>& rows) {
  json out = json::array();
  for (const auto& x : rows)
    out.push_back({{"true_nT", vec_json(x.true_nT)},
                   {"measured_nT", vec_json(x.measured_nT)},
                   {"corrected_nT", vec_json(x.corrected_nT)},
                   {"error_nT", vec_json(x.error_nT)},
                   {"error_modulus_nT", x.error_modulus_nT},
                   {"limit_per_axis_nT", x.limit_per_axis_nT},
                   {"passed", x.passed}});
  for (std::size_t k = 0; k < rows.size(); ++k) {
    // null: not determined (a single zero-field session and no station repeatability).
    out[k]["U_nT"] = rows[k].U_nT ? vec_json(*rows[k].U_nT) : json();
    if (rows[k].decision) out[k]["decision"] = to_string(*rows[k].decision);
    if (!rows[k].kind.empty()) out[k]["kind"] = rows[k].kind;
    if (rows[k].temperature_C) out[k]["temperature_C"] = *rows[k].temperature_C;
  }
  return out;
}

namespace {
// A row's stored decision. Before rules were named a row said only "conditional", under the
// guarded rule with its non-binary middle: the side of the limit its error is on tells which.
Decision stored_decision(const common::JsonReader& d, const ValidationRow& row) {
  const std::string word =
      d.choice({"pass", "conditional_pass", "conditional_fail", "fail", "conditional"});
  if (word != "conditional") return *decision_from_string(word);
  return (row.error_nT.cwiseAbs().array() <= row.limit_per_axis_nT).all()
             ? Decision::conditional_pass
             : Decision::conditional_fail;
}
}  // namespace

std::vector<ValidationRow> validation_rows_from_json(const json& j, const std::string& where) {
  const common::Json doc = j;
  const common::JsonReader r(doc, where);
  std::vector<ValidationRow> rows;
  try {
    const std::size_t n = r.array(false);
    for (std::size_t k = 0; k < n; ++k) {
      const auto x = r[k];
      ValidationRow v;
      v.true_nT = read_vec(x.at("true_nT"));
      v.measured_nT = read_vec(x.at("measured_nT"));
      v.corrected_nT = read_vec(x.at("corrected_nT"));
      v.error_nT = read_vec(x.at("error_nT"));
      v.error_modulus_nT = x.at("error_modulus_nT").number();
      v.limit_per_axis_nT = x.at("limit_per_axis_nT").number();
      v.passed = x.at("passed").boolean();
      if (const auto u = x.get("U_nT"); u && !u->json().is_null()) v.U_nT = read_vec(*u);
      if (const auto d = x.get("decision")) v.decision = stored_decision(*d, v);
      if (const auto kind = x.get("kind")) v.kind = kind->string();
      if (const auto t = x.get("temperature_C")) v.temperature_C = t->number();
      rows.push_back(v);
    }
  } catch (const common::JsonError& e) {
    throw common::InputError(e.what());
  }
  return rows;
}

namespace {

// How the scale, non-orthogonality and misalignment compose A; docs/calibration.md.
constexpr const char* kDecompositionConvention =
    "A = diag(scale) · N, N's rows the unit sensing directions in the coil frame; "
    "non_orthogonality_deg = 90° − angle between the sensing directions of (y,z), (z,x), (x,y); "
    "misalignment_deg = rotation vector from the coil frame to the sensor frame "
    "(x along n_x, y in the n_x–n_y plane)";

json decomposition_json(const Decomposition& d) {
  return {{"scale", vec_json(d.scale)},
          {"non_orthogonality_deg", vec_json(d.non_orthogonality_deg)},
          {"misalignment_deg", vec_json(d.misalignment_deg)},
          {"convention", kDecompositionConvention}};
}

Decomposition read_decomposition(const common::JsonReader& j) {
  Decomposition d;
  d.scale = read_vec_or_nan(j.at("scale"));
  d.non_orthogonality_deg = read_vec_or_nan(j.at("non_orthogonality_deg"));
  d.misalignment_deg = read_vec_or_nan(j.at("misalignment_deg"));
  return d;
}

json matrix_json(const Eigen::Matrix<double, 21, 21>& m) {
  json rows = json::array();
  for (int i = 0; i < 21; ++i) {
    json row = json::array();
    for (int k = 0; k < 21; ++k) row.push_back(number_json(m(i, k)));
    rows.push_back(row);
  }
  return rows;
}

Eigen::Matrix<double, 21, 21> read_matrix21(const common::JsonReader& j) {
  Eigen::Matrix<double, 21, 21> m;
  if (j.array(false) != 21) j.fail("must have 21 rows");
  for (std::size_t i = 0; i < 21; ++i) {
    const auto row = j[i];
    if (row.array(false) != 21) row.fail("must have 21 values");
    for (std::size_t k = 0; k < 21; ++k) {
      // null is an infinite variance (a line without known noise).
      const auto x = row[k];
      m(static_cast<Eigen::Index>(i), static_cast<Eigen::Index>(k)) =
          x.json().is_null() ? std::numeric_limits<double>::infinity() : x.number();
    }
  }
  return m;
}

json budget_json(const std::vector<BudgetSource>& budget) {
  json out = json::array();
  for (const auto& b : budget) {
    json source = {{"source", b.source},
                   {"type", b.type},
                   {"dof", b.dof ? json(*b.dof) : json()},
                   {"undetermined", b.undetermined},
                   {"covariance", matrix_json(b.covariance)}};
    if (!b.group.empty()) source["group"] = b.group;
    out.push_back(std::move(source));
  }
  return out;
}

std::vector<BudgetSource> read_budget(const common::JsonReader& j) {
  std::vector<BudgetSource> out;
  for (std::size_t k = 0, n = j.array(false); k < n; ++k) {
    const auto b = j[k];
    BudgetSource s;
    s.source = b.at("source").string();
    s.type = b.at("type").choice({"A", "B"});
    if (const auto d = b.get("dof"); d && !d->json().is_null()) s.dof = d->number();
    const auto u = b.at("undetermined");
    for (std::size_t i = 0, m = u.array(false); i < m; ++i)
      s.undetermined.push_back(static_cast<int>(u[i].integer(0, 20)));
    s.covariance = read_matrix21(b.at("covariance"));
    if (const auto g = b.get("group")) s.group = g->string();
    out.push_back(std::move(s));
  }
  return out;
}

}  // namespace

json figures_json(const ParameterFigures& f) {
  json j = {{"B0_nT", vec_json(f.B0_nT)},
            {"b_nT", vec_json(f.b_nT)},
            {"b_ij_nT", mat_json(f.b_ij_nT)},
            {"A", mat_json(f.A)}};
  if (f.decomposition) j["decomposition"] = decomposition_json(*f.decomposition);
  return j;
}

ParameterFigures read_figures(const common::JsonReader& j) {
  ParameterFigures f;
  f.B0_nT = read_vec_or_nan(j.at("B0_nT"));
  f.b_nT = read_vec_or_nan(j.at("b_nT"));
  f.b_ij_nT = read_mat_or_nan(j.at("b_ij_nT"));
  f.A = read_mat_or_nan(j.at("A"));
  if (const auto d = j.get("decomposition")) f.decomposition = read_decomposition(*d);
  return f;
}

json decomposition_value_json(const Decomposition& d) { return decomposition_json(d); }
json stored_budget_json(const std::vector<BudgetSource>& b) { return budget_json(b); }
std::vector<BudgetSource> read_stored_budget(const common::JsonReader& j) { return read_budget(j); }
Decomposition read_decomposition_value(const common::JsonReader& j) {
  return read_decomposition(j);
}

}  // namespace stored

using stored::mat_json;
using stored::read_mat;
using stored::read_vec;
using stored::vec_json;

Validity validity_of(calib::Model model, const std::vector<Vec3>& fit_fields_nT) {
  Validity v;
  for (int j = 0; j < 3; ++j) {
    auto& ranges = v.ranges_nT[static_cast<std::size_t>(j)];
    if (model == calib::Model::affine) {
      // The other axes' steps put 0 on this one: the line runs through it.
      double lo = 0.0, hi = 0.0;
      for (const auto& B : fit_fields_nT) {
        lo = std::min(lo, B(j));
        hi = std::max(hi, B(j));
      }
      if (lo < hi) ranges.emplace_back(lo, hi);
      continue;
    }
    double neg_lo = 0.0, neg_hi = -std::numeric_limits<double>::infinity();
    double pos_lo = std::numeric_limits<double>::infinity(), pos_hi = 0.0;
    for (const auto& B : fit_fields_nT) {
      // The paper models' lines are fitted on single-axis dwells only.
      if ((B.array() != 0.0).count() != 1) continue;
      if (B(j) < 0.0) {
        neg_lo = std::min(neg_lo, B(j));
        neg_hi = std::max(neg_hi, B(j));
      } else if (B(j) > 0.0) {
        pos_lo = std::min(pos_lo, B(j));
        pos_hi = std::max(pos_hi, B(j));
      }
    }
    if (std::isfinite(neg_hi)) ranges.emplace_back(neg_lo, neg_hi);
    if (std::isfinite(pos_lo)) ranges.emplace_back(pos_lo, pos_hi);
  }
  return v;
}

bool Validity::covers(const Vec3& B_nT) const {
  for (int j = 0; j < 3; ++j) {
    bool inside = false;
    for (const auto& [lo, hi] : ranges_nT[static_cast<std::size_t>(j)])
      inside = inside || (B_nT(j) >= lo && B_nT(j) <= hi);
    if (!inside) return false;
  }
  return true;
}

std::string Validity::text() const {
  std::string out;
  for (int j = 0; j < 3; ++j) {
    std::string axis;
    for (const auto& [lo, hi] : ranges_nT[static_cast<std::size_t>(j)])
      axis += (axis.empty() ? "" : " and ") + fmt::format("{:g} to {:g}", lo, hi);
    out += (j ? "; " : "") + std::string(calib::axis_name(j)) + ": " +
           (axis.empty() ? "none" : axis + " nT");
  }
  if (temperature_C)
    out += fmt::format("; sensor temperature {:.1f} to {:.1f} °C", temperature_C->first,
                       temperature_C->second);
  return out;
}

nlohmann::json Validity::to_json() const {
  nlohmann::json axes = nlohmann::json::object();
  for (int j = 0; j < 3; ++j) {
    nlohmann::json list = nlohmann::json::array();
    for (const auto& [lo, hi] : ranges_nT[static_cast<std::size_t>(j)]) list.push_back({lo, hi});
    axes[calib::axis_name(j)] = list;
  }
  nlohmann::json out = {{"ranges_nT", axes}};
  if (temperature_C) out["temperature_C"] = {temperature_C->first, temperature_C->second};
  return out;
}

Validity Validity::from_json(const common::JsonReader& j) {
  Validity v;
  j.object({"ranges_nT", "temperature_C"});
  if (const auto t = j.get("temperature_C")) {
    if (t->array(false) != 2) t->fail("must be [from, to]");
    v.temperature_C = std::pair{(*t)[0].number(), (*t)[1].number()};
  }
  const auto axes = j.at("ranges_nT");
  axes.object({"x", "y", "z"});
  for (int a = 0; a < 3; ++a) {
    const auto list = axes.at(calib::axis_name(a));
    for (std::size_t k = 0, n = list.array(false); k < n; ++k) {
      const auto pair = list[k];
      if (pair.array(false) != 2) pair.fail("must be [from, to]");
      const double lo = pair[0].number(), hi = pair[1].number();
      if (!(lo <= hi)) pair.fail("must be [from, to] with from <= to");
      v.ranges_nT[static_cast<std::size_t>(a)].emplace_back(lo, hi);
    }
  }
  return v;
}

nlohmann::json FitSummary::to_json() const {
  using nlohmann::json;
  json params = {{"B0_nT", vec_json(B0_nT)}, {"b_nT", vec_json(b_nT)}, {"A", mat_json(A)}};
  if (b_ij_nT) params["b_ij_nT"] = mat_json(*b_ij_nT);
  if (decomposition) params["decomposition"] = stored::decomposition_value_json(*decomposition);
  json sig = {{"B0_nT", vec_json(B0_sigma_nT)},
              {"b_nT", vec_json(b_sigma_nT)},
              {"b_ij_nT", mat_json(b_ij_sigma_nT)},
              {"A", mat_json(A_sigma)}};
  if (decomposition_sigma)
    sig["decomposition"] = stored::decomposition_value_json(*decomposition_sigma);
  json sessions = json::array();
  for (const auto& m : session_means_nT) sessions.push_back(vec_json(m));
  json diags = json::array();
  for (const auto& d : diagnostics) {
    json row = {{"code", d.code}, {"message", d.message}};
    if (d.step) row["step"] = *d.step;
    diags.push_back(row);
  }
  json out = {{"parameters", params},
              {"uncertainties", sig},
              {"diagnostics", diags},
              {"zero_field",
               {{"session_means_nT", sessions}, {"spread_sd_nT", vec_json(session_spread_sd_nT)}}},
              {"fit",
               {{"cond_A", cond_A},
                {"residual_rms_nT", mat_json(residual_rms_nT)},
                {"residual_rms_axis_nT", vec_json(residual_rms_axis_nT)},
                {"loo_cv_rms_nT", loo_cv_rms_nT ? json(*loo_cv_rms_nT) : json()},
                {"n_steps", n_steps}}}};
  if (expanded) out["expanded_uncertainties"] = stored::figures_json(*expanded);
  if (coverage_factors) out["coverage_factors"] = stored::figures_json(*coverage_factors);
  if (degrees_of_freedom) out["degrees_of_freedom"] = stored::figures_json(*degrees_of_freedom);
  if (estimator) out["fit"]["estimator"] = calib::to_string(*estimator);
  if (!budget.empty()) {
    Eigen::Matrix<double, 21, 21> total = Eigen::Matrix<double, 21, 21>::Zero();
    for (const auto& b : budget) total += b.covariance;
    out["covariance"] = {{"parameters", calib::parameter_names()},
                         {"matrix", stored::matrix_json(total)}};
    out["uncertainty_budget"] = stored::stored_budget_json(budget);
  }
  if (repeatability)
    out["repeatability"] = {
        {"sd_nT", repeatability->sd_nT ? vec_json(*repeatability->sd_nT) : json()},
        {"dof", repeatability->dof ? json(*repeatability->dof) : json()},
        {"source", repeatability->source}};
  if (validity) out["validity"] = validity->to_json();
  if (tempco) {
    out["parameters"]["tempco"] = {{"offset_nT_per_C", vec_json(tempco->offset_nT_per_C)},
                                   {"scale_ppm_per_C", vec_json(tempco->scale_ppm_per_C)},
                                   {"T_ref_C", tempco->T_ref_C}};
    // T_ref is chosen, not measured: its U is 0.
    out["expanded_uncertainties"]["tempco"] = {
        {"offset_nT_per_C", vec_json(tempco->offset_U_nT_per_C)},
        {"scale_ppm_per_C", vec_json(tempco->scale_U_ppm_per_C)},
        {"T_ref_C", 0.0}};
    out["fit"]["plateaus"] = tempco->plateaus;
    if (reference_C) out["fit"]["reference_C"] = *reference_C;
  }
  if (noise) {
    out["noise"] = {{"sample_sd_nT", vec_json(noise->sample_sd_nT)}, {"dof", noise->dof}};
    if (const auto& c = noise->character; c && c->sessions > 0) {
      json allan = json::array();
      for (const auto& a : c->allan)
        allan.push_back({{"tau_s", a.tau_s}, {"adev_nT", vec_json(a.adev_nT)}, {"pairs", a.pairs}});
      out["noise"]["sample_interval_s"] = c->sample_interval_s;
      out["noise"]["white_nT_per_rtHz"] = vec_json(c->white_nT_per_rtHz);
      out["noise"]["allan"] = allan;
      out["noise"]["drift_nT_per_min"] = vec_json(c->drift_nT_per_min);
      out["noise"]["sessions"] = c->sessions;
    }
  }
  return out;
}

FitSummary FitSummary::from_json(const nlohmann::json& stored, const std::string& where) {
  const common::Json doc = stored;
  const common::JsonReader r(doc, where);
  FitSummary f;
  try {
    const auto p = r.at("parameters");
    f.B0_nT = read_vec(p.at("B0_nT"));
    f.b_nT = read_vec(p.at("b_nT"));
    f.A = read_mat(p.at("A"));
    if (const auto b = p.get("b_ij_nT")) f.b_ij_nT = read_mat(*b);
    if (const auto d = p.get("decomposition"))
      f.decomposition = stored::read_decomposition_value(*d);
    if (const auto e = r.get("expanded_uncertainties")) f.expanded = stored::read_figures(*e);
    if (const auto k = r.get("coverage_factors")) f.coverage_factors = stored::read_figures(*k);
    if (const auto d = r.get("degrees_of_freedom")) f.degrees_of_freedom = stored::read_figures(*d);
    if (const auto b = r.get("uncertainty_budget")) f.budget = stored::read_stored_budget(*b);
    if (const auto v = r.get("validity")) f.validity = Validity::from_json(*v);
    if (const auto t = p.get("tempco")) {
      Tempco tc;
      tc.offset_nT_per_C = read_vec(t->at("offset_nT_per_C"));
      tc.scale_ppm_per_C = read_vec(t->at("scale_ppm_per_C"));
      tc.T_ref_C = t->at("T_ref_C").number();
      const auto U = r.at("expanded_uncertainties").at("tempco");
      tc.offset_U_nT_per_C = read_vec(U.at("offset_nT_per_C"));
      tc.scale_U_ppm_per_C = read_vec(U.at("scale_ppm_per_C"));
      if (f.validity && f.validity->temperature_C)
        std::tie(tc.min_C, tc.max_C) = *f.validity->temperature_C;
      if (const auto n = r.at("fit").get("plateaus"))
        tc.plateaus = static_cast<int>(n->integer(0, 1000));
      if (const auto c = r.at("fit").get("reference_C")) f.reference_C = c->number();
      f.tempco = tc;
    }
    if (const auto rep = r.get("repeatability")) {
      Repeatability x;
      if (const auto sd = rep->at("sd_nT"); !sd.json().is_null()) x.sd_nT = read_vec(sd);
      if (const auto d = rep->at("dof"); !d.json().is_null()) x.dof = d.number();
      x.source = rep->at("source").string();
      f.repeatability = x;
    }
    if (const auto n = r.get("noise")) {
      f.noise = NoiseFigures{read_vec(n->at("sample_sd_nT")), n->at("dof").number(), std::nullopt};
      if (const auto w = n->get("white_nT_per_rtHz")) {
        calib::NoiseCharacter c;
        c.white_nT_per_rtHz = read_vec(*w);
        c.sample_interval_s = n->at("sample_interval_s").number();
        c.drift_nT_per_min = read_vec(n->at("drift_nT_per_min"));
        c.sessions = static_cast<std::size_t>(n->at("sessions").integer(0, 1u << 30));
        const auto allan = n->at("allan");
        for (std::size_t k = 0, m = allan.array(false); k < m; ++k)
          c.allan.push_back({allan[k].at("tau_s").number(), read_vec(allan[k].at("adev_nT")),
                             static_cast<std::size_t>(allan[k].at("pairs").integer(0, 1u << 30))});
        f.noise->character = c;
      }
    }
    if (const auto diags = r.get("diagnostics")) {
      for (std::size_t k = 0, n = diags->array(false); k < n; ++k) {
        const auto d = (*diags)[k];
        Diagnostic x{d.at("code").string(), d.at("message").string(), std::nullopt};
        if (const auto step = d.get("step")) x.step = static_cast<int>(step->integer(0, 1u << 30));
        f.diagnostics.push_back(x);
      }
    }
    const auto u = r.at("uncertainties");
    // An unknown 1σ is +inf, which JSON holds as null.
    auto inf_for_nan = [](auto m) {
      return m.unaryExpr(
          [](double x) { return x == x ? x : std::numeric_limits<double>::infinity(); });
    };
    f.B0_sigma_nT = inf_for_nan(stored::read_vec_or_nan(u.at("B0_nT")));
    f.b_sigma_nT = inf_for_nan(stored::read_vec_or_nan(u.at("b_nT")));
    f.b_ij_sigma_nT = inf_for_nan(stored::read_mat_or_nan(u.at("b_ij_nT")));
    f.A_sigma = inf_for_nan(stored::read_mat_or_nan(u.at("A")));
    if (const auto d = u.get("decomposition"))
      f.decomposition_sigma = stored::read_decomposition_value(*d);
    const auto z = r.at("zero_field");
    const auto means = z.at("session_means_nT");
    for (std::size_t k = 0, n = means.array(false); k < n; ++k)
      f.session_means_nT.push_back(read_vec(means[k]));
    f.session_spread_sd_nT = read_vec(z.at("spread_sd_nT"));
    const auto fit = r.at("fit");
    if (const auto e = fit.get("estimator")) {
      std::vector<std::string> names;
      for (const auto x : calib::all_estimators()) names.emplace_back(calib::to_string(x));
      f.estimator = calib::estimator_from_string(e->choice(names));
    }
    f.cond_A = fit.at("cond_A").number();
    f.residual_rms_nT = read_mat(fit.at("residual_rms_nT"));
    f.residual_rms_axis_nT = read_vec(fit.at("residual_rms_axis_nT"));
    if (const auto loo = fit.get("loo_cv_rms_nT"); loo && !loo->json().is_null())
      f.loo_cv_rms_nT = loo->number();
    f.n_steps = static_cast<std::size_t>(fit.at("n_steps").integer(0, 1u << 30));
  } catch (const common::JsonError& e) {
    throw common::InputError(e.what());
  }
  return f;
}

}  // namespace hb::analysis
