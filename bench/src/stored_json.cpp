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
      rows.push_back(v);
    }
  } catch (const common::JsonError& e) {
    throw InputError(e.what());
  }
  return rows;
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
  json sig = {{"B0_nT", vec_json(B0_sigma_nT)},
              {"b_nT", vec_json(b_sigma_nT)},
              {"b_ij_nT", mat_json(b_ij_sigma_nT)},
              {"A", mat_json(A_sigma)}};
  json sessions = json::array();
  for (const auto& m : session_means_nT) sessions.push_back(vec_json(m));
  return {{"parameters", params},
          {"uncertainties", sig},
          {"zero_field",
           {{"session_means_nT", sessions}, {"spread_sd_nT", vec_json(session_spread_sd_nT)}}},
          {"fit",
           {{"cond_A", cond_A},
            {"residual_rms_nT", mat_json(residual_rms_nT)},
            {"residual_rms_axis_nT", vec_json(residual_rms_axis_nT)},
            {"loo_cv_rms_nT", loo_cv_rms_nT ? json(*loo_cv_rms_nT) : json()},
            {"n_steps", n_steps}}}};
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
