// calib::fit: the models' fits (fit_paper.cpp, fit_affine.cpp) on their shared parts
// (fit_parts.hpp).
#include "hb/calib/fit.hpp"

#include <cmath>

#include "fit_parts.hpp"

namespace hb::calib {

FitResult fit(Model model, const std::vector<Observation>& observations,
              const FitOptions& options) {
  return model == Model::affine ? fit_detail::fit_affine(observations, options)
                                : fit_detail::fit_paper(model, observations, options);
}

ReadingTerms reading_terms(const FitResult& fit, const Vec3& noise_var_nT2, double noise_dof) {
  ReadingTerms t;
  t.noise_var_nT2 = noise_var_nT2;
  t.noise_dof = noise_dof;
  if (fit.repeatability_sd_nT) t.repeatability_var_nT2 = fit.repeatability_sd_nT->cwiseAbs2();
  t.repeatability_dof = fit.repeatability_dof;
  // Measured from the sessions' spread, it is the same estimate as B0's own term.
  if (std::isfinite(fit.repeatability_dof)) t.repeatability_group = kSessionSpreadGroup;
  return t;
}

}  // namespace hb::calib
