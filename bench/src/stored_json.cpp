#include "stored_json.hpp"

#include "hb/bench/errors.hpp"

namespace hb::bench {

namespace detail {

using nlohmann::json;

json vec_json(const Vec3& v) { return json::array({v[0], v[1], v[2]}); }

json mat_json(const Mat3& m) {
  json rows = json::array();
  for (int i = 0; i < 3; ++i) rows.push_back(json::array({m(i, 0), m(i, 1), m(i, 2)}));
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

Vec3 to_eigen(const db::Vec3& v) { return {v[0], v[1], v[2]}; }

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
    if (rows[k].U_nT) out[k]["U_nT"] = vec_json(*rows[k].U_nT);
    if (!rows[k].decision.empty()) out[k]["decision"] = rows[k].decision;
  }
  return out;
}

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
      if (const auto u = x.get("U_nT")) v.U_nT = read_vec(*u);
      if (const auto d = x.get("decision")) v.decision = d->string();
      rows.push_back(v);
    }
  } catch (const common::JsonError& e) {
    throw InputError(e.what());
  }
  return rows;
}

namespace {

// How the scale, non-orthogonality and misalignment compose A; docs/calibration.md.
constexpr const char* kDecompositionConvention =
    "A = R(misalignment) · T(non_orthogonality) · diag(scale)";

json decomposition_json(const Decomposition& d) {
  return {{"scale", vec_json(d.scale)},
          {"non_orthogonality_deg", vec_json(d.non_orthogonality_deg)},
          {"misalignment_deg", vec_json(d.misalignment_deg)},
          {"convention", kDecompositionConvention}};
}

Decomposition read_decomposition(const common::JsonReader& j) {
  Decomposition d;
  d.scale = read_vec(j.at("scale"));
  d.non_orthogonality_deg = read_vec(j.at("non_orthogonality_deg"));
  d.misalignment_deg = read_vec(j.at("misalignment_deg"));
  return d;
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
  f.B0_nT = read_vec(j.at("B0_nT"));
  f.b_nT = read_vec(j.at("b_nT"));
  f.b_ij_nT = read_mat(j.at("b_ij_nT"));
  f.A = read_mat(j.at("A"));
  if (const auto d = j.get("decomposition")) f.decomposition = read_decomposition(*d);
  return f;
}

json decomposition_value_json(const Decomposition& d) { return decomposition_json(d); }
Decomposition read_decomposition_value(const common::JsonReader& j) {
  return read_decomposition(j);
}

}  // namespace detail

using detail::mat_json;
using detail::read_mat;
using detail::read_vec;
using detail::vec_json;

nlohmann::json FitSummary::to_json() const {
  using nlohmann::json;
  json params = {{"B0_nT", vec_json(B0_nT)}, {"b_nT", vec_json(b_nT)}, {"A", mat_json(A)}};
  if (b_ij_nT) params["b_ij_nT"] = mat_json(*b_ij_nT);
  if (decomposition) params["decomposition"] = detail::decomposition_value_json(*decomposition);
  json sig = {{"B0_nT", vec_json(B0_sigma_nT)},
              {"b_nT", vec_json(b_sigma_nT)},
              {"b_ij_nT", mat_json(b_ij_sigma_nT)},
              {"A", mat_json(A_sigma)}};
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
  if (expanded) out["expanded_uncertainties"] = detail::figures_json(*expanded);
  if (coverage_factors) out["coverage_factors"] = detail::figures_json(*coverage_factors);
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
      f.decomposition = detail::read_decomposition_value(*d);
    if (const auto e = r.get("expanded_uncertainties")) f.expanded = detail::read_figures(*e);
    if (const auto k = r.get("coverage_factors")) f.coverage_factors = detail::read_figures(*k);
    if (const auto diags = r.get("diagnostics")) {
      for (std::size_t k = 0, n = diags->array(false); k < n; ++k) {
        const auto d = (*diags)[k];
        Diagnostic x{d.at("code").string(), d.at("message").string(), std::nullopt};
        if (const auto step = d.get("step")) x.step = static_cast<int>(step->integer(0, 1u << 30));
        f.diagnostics.push_back(x);
      }
    }
    const auto u = r.at("uncertainties");
    f.B0_sigma_nT = read_vec(u.at("B0_nT"));
    f.b_sigma_nT = read_vec(u.at("b_nT"));
    f.b_ij_sigma_nT = read_mat(u.at("b_ij_nT"));
    f.A_sigma = read_mat(u.at("A"));
    const auto z = r.at("zero_field");
    const auto means = z.at("session_means_nT");
    for (std::size_t k = 0, n = means.array(false); k < n; ++k)
      f.session_means_nT.push_back(read_vec(means[k]));
    f.session_spread_sd_nT = read_vec(z.at("spread_sd_nT"));
    const auto fit = r.at("fit");
    f.cond_A = fit.at("cond_A").number();
    f.residual_rms_nT = read_mat(fit.at("residual_rms_nT"));
    f.residual_rms_axis_nT = read_vec(fit.at("residual_rms_axis_nT"));
    if (const auto loo = fit.get("loo_cv_rms_nT"); loo && !loo->json().is_null())
      f.loo_cv_rms_nT = loo->number();
    f.n_steps = static_cast<std::size_t>(fit.at("n_steps").integer(0, 1u << 30));
  } catch (const common::JsonError& e) {
    throw InputError(e.what());
  }
  return f;
}

}  // namespace hb::bench
