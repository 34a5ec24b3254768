#include "hb/calib/design.hpp"

#include <algorithm>
#include <cmath>
#include <map>
#include <set>

#include <Eigen/LU>
#include <Eigen/QR>

namespace hb::calib {

namespace {

// Rank of the rows [1, Bx, By, Bz] over the non-zero fit fields, on columns scaled to unit
// maximum (nT and the constant 1 differ by orders of magnitude).
Eigen::Index affine_rank(const std::vector<DesignPoint>& points) {
  std::vector<Vec3> fields;
  for (const auto& p : points)
    if (p.role == Role::fit && !p.applied_nT.isZero(0.0)) fields.push_back(p.applied_nT);
  if (fields.empty()) return 0;
  Eigen::MatrixXd X(static_cast<Eigen::Index>(fields.size()), 4);
  for (Eigen::Index k = 0; k < X.rows(); ++k) {
    X(k, 0) = 1.0;
    X.block<1, 3>(k, 1) = fields[static_cast<std::size_t>(k)].transpose();
  }
  for (int c = 1; c < 4; ++c) {
    const double m = X.col(c).cwiseAbs().maxCoeff();
    if (m > 0.0) X.col(c) /= m;
  }
  Eigen::ColPivHouseholderQR<Eigen::MatrixXd> qr(X);
  qr.setThreshold(1e-9);
  return qr.rank();
}

}  // namespace

std::optional<std::string> design_shortfall(Model model, const std::vector<DesignPoint>& points) {
  if (model == Model::affine) {
    const auto r = affine_rank(points);
    if (r < 4)
      return "needs non-zero fit fields whose design [1, Bx, By, Bz] has rank 4 (found rank " +
             std::to_string(r) + ")";
    return std::nullopt;
  }
  const bool zero_field = std::any_of(points.begin(), points.end(),
                                      [](const auto& p) { return p.role == Role::zero_field; });
  if (!zero_field) return "needs a zero-field step";
  for (int axis = 0; axis < 3; ++axis) {
    std::set<double> levels;
    for (const auto& p : points) {
      const Vec3& f = p.applied_nT;
      const bool single_axis = f((axis + 1) % 3) == 0.0 && f((axis + 2) % 3) == 0.0;
      if (p.role == Role::fit && single_axis && f(axis) != 0.0) levels.insert(f(axis));
    }
    if (levels.size() < 2)
      return "needs at least 2 distinct non-zero single-axis levels on axis " +
             std::string(axis_name(axis)) + " (found " + std::to_string(levels.size()) + ")";
  }
  return std::nullopt;
}

std::optional<std::string> uncertainty_shortfall(Model model,
                                                 const std::vector<DesignPoint>& points) {
  auto few_samples = [](const std::vector<const DesignPoint*>& pts) {
    return std::any_of(pts.begin(), pts.end(),
                       [](const DesignPoint* p) { return p->samples < kMinSamplesForWeights; });
  };
  auto fewest = [](const std::vector<const DesignPoint*>& pts) {
    std::size_t n = pts.front()->samples;
    for (const auto* p : pts) n = std::min(n, p->samples);
    return n;
  };
  const std::string need = " (give it more levels, or " + std::to_string(kMinSamplesForWeights) +
                           " or more samples per dwell)";
  if (model == Model::affine) {
    std::vector<const DesignPoint*> fit;
    for (const auto& p : points)
      if (p.role == Role::fit && !p.applied_nT.isZero(0.0)) fit.push_back(&p);
    if (fit.size() == 4 && few_samples(fit))
      return "fits 4 points with as many parameters, and a dwell of " +
             std::to_string(fewest(fit)) + " samples (" + fit.front()->source +
             ") cannot give the noise: its uncertainties would not be determined" + need;
    return std::nullopt;
  }
  for (int axis = 0; axis < 3; ++axis) {
    std::vector<const DesignPoint*> line;
    std::set<double> levels;
    for (const auto& p : points) {
      const Vec3& f = p.applied_nT;
      if (p.role == Role::fit && f(axis) != 0.0 && f((axis + 1) % 3) == 0.0 &&
          f((axis + 2) % 3) == 0.0) {
        line.push_back(&p);
        levels.insert(f(axis));
      }
    }
    if (line.size() == 2 && levels.size() == 2 && few_samples(line))
      return "the line of axis " + std::string(axis_name(axis)) + " (" + line.front()->source +
             ") has 2 levels and dwells of " + std::to_string(fewest(line)) +
             " samples: no degree of freedom is left for its uncertainty" + need;
  }
  return std::nullopt;
}

Vec3 effective_sample_sigma_nT(double noise_sigma_nT, double quantum_nT, double coil_noise_sigma_nT,
                               const Mat3& A) {
  // Independent coil noise on each axis reaches output i through row i of A; together with the
  // sensor's it is the noise the readings are rounded under.
  const Vec3 coil = coil_noise_sigma_nT * coil_noise_sigma_nT * A.cwiseAbs2().rowwise().sum();
  Vec3 out;
  for (int i = 0; i < 3; ++i)
    out(i) = std::sqrt(rounded_spread_variance_nT2(
        quantum_nT, std::sqrt(noise_sigma_nT * noise_sigma_nT + coil(i))));
  return out;
}

Vec3 dwell_rounding_nT(double noise_sigma_nT, double quantum_nT, double coil_noise_sigma_nT,
                       const Mat3& A) {
  const Vec3 coil = coil_noise_sigma_nT * coil_noise_sigma_nT * A.cwiseAbs2().rowwise().sum();
  Vec3 out;
  for (int i = 0; i < 3; ++i)
    out(i) = rounding_sigma_nT(quantum_nT, std::sqrt(noise_sigma_nT * noise_sigma_nT + coil(i)));
  return out;
}

Vec3 dwell_mean_variance(const NoiseModel& noise, std::size_t samples) {
  return noise.sample_sigma_nT.cwiseAbs2() /
             static_cast<double>(std::max<std::size_t>(samples, 1)) +
         noise.rounding_nT.cwiseAbs2();
}

PredictedSigmas predict_paper_sigmas(const PaperDesign& design) {
  const std::set<double> distinct(design.levels_nT.begin(), design.levels_nT.end());
  if (distinct.size() < 2 || distinct.count(0.0) != 0) {
    throw CalibError("design: needs at least 2 distinct non-zero levels");
  }
  if (design.samples_per_step == 0 || design.sessions == 0 || design.samples_per_session == 0) {
    throw CalibError("design: samples per step, sessions and samples per session must be > 0");
  }
  const double n = static_cast<double>(design.levels_nT.size());
  double xm = 0.0;
  for (double x : design.levels_nT) xm += x;
  xm /= n;
  double Sxx = 0.0;
  for (double x : design.levels_nT) Sxx += (x - xm) * (x - xm);
  const double sigma2 = design.sample_sigma_nT * design.sample_sigma_nT;
  const double sigma_m = std::sqrt(sigma2 / static_cast<double>(design.samples_per_step));
  const double slope = sigma_m / std::sqrt(Sxx);
  const double intercept = sigma_m * std::sqrt(1.0 / n + xm * xm / Sxx);
  // Variance of one zero-field session mean about B0: its power-up offset and its noise.
  const double ns = static_cast<double>(design.sessions);
  const double session_var = design.session_sigma_nT * design.session_sigma_nT +
                             sigma2 / static_cast<double>(design.samples_per_session);
  // Sweep session's offset (session_var) plus B0's error (session_var/ns), as in fit.cpp.
  const double common_var = session_var * (1.0 + 1.0 / ns);

  PredictedSigmas p;
  p.B0_nT = Vec3::Constant(std::sqrt(session_var / ns));
  p.A = Mat3::Constant(slope);
  p.b_ij_nT = Mat3::Constant(std::sqrt(intercept * intercept + common_var));
  p.b_nT = Vec3::Constant(std::sqrt(3.0 * intercept * intercept + 9.0 * common_var));
  return p;
}

namespace {

// The plan's dwells as observations of W = A·B + offset of their power session, with the
// sems of the noise model.
std::vector<Observation> expected_run(const std::vector<PlannedDwell>& plan,
                                      const NoiseModel& noise, const std::map<int, Vec3>& offsets) {
  std::vector<Observation> obs;
  for (std::size_t k = 0; k < plan.size(); ++k) {
    const PlannedDwell& d = plan[k];
    Observation o;
    o.role = d.role;
    o.applied_nT = d.applied_nT;
    o.session = d.session;
    o.power_session = d.power_session;
    o.step = static_cast<int>(k);
    Vec3 W = noise.A * d.applied_nT;
    if (const auto it = offsets.find(d.power_session); it != offsets.end()) W += it->second;
    o.stats.n = d.samples;
    o.stats.mean_nT = W;
    o.stats.min_nT = W;
    o.stats.max_nT = W;
    o.stats.sd_nT = noise.sample_sigma_nT;
    o.stats.rounding_nT = noise.rounding_nT;
    o.stats.sem_nT = dwell_mean_variance(noise, d.samples).cwiseSqrt();
    obs.push_back(o);
  }
  return obs;
}

bool spread_based(const CovarianceComponent& c) {
  return c.source == "zero-field sessions" || c.source.rfind("power-up offset", 0) == 0;
}

}  // namespace

Prediction predict(Model model, const std::vector<PlannedDwell>& plan, const NoiseModel& noise,
                   const FitOptions& options) {
  // The power sessions holding zero-field dwells, in order; their offsets get a zero mean and
  // a sample variance of exactly v = σ_s² + σ²/N_s + r² (that of one session mean about B0,
  // r what rounding leaves in it).
  std::vector<int> zero_sessions;
  double zero_samples = 0.0;
  for (const auto& d : plan)
    if (d.role == Role::zero_field) {
      if (std::find(zero_sessions.begin(), zero_sessions.end(), d.power_session) ==
          zero_sessions.end())
        zero_sessions.push_back(d.power_session);
      zero_samples += static_cast<double>(d.samples);
    }
  std::map<int, Vec3> offsets;
  const auto K = static_cast<double>(zero_sessions.size());
  if (zero_sessions.size() > 1) {
    const double per_session = zero_samples / K;
    const Vec3 v = Vec3::Constant(noise.session_sigma_nT * noise.session_sigma_nT) +
                   noise.sample_sigma_nT.cwiseAbs2() / per_session + noise.rounding_nT.cwiseAbs2();
    double ss = 0.0;
    for (std::size_t g = 0; g < zero_sessions.size(); ++g)
      ss += std::pow(static_cast<double>(g) - (K - 1.0) / 2.0, 2);
    for (std::size_t g = 0; g < zero_sessions.size(); ++g) {
      const double z = (static_cast<double>(g) - (K - 1.0) / 2.0) / std::sqrt(ss / (K - 1.0));
      offsets[zero_sessions[g]] = z * v.cwiseSqrt();
    }
  }
  const FitResult expected = fit(model, expected_run(plan, noise, offsets), options);
  Prediction p;
  p.budget = parameter_budget(expected.calibration.A(), expected.components);

  std::vector<std::size_t> vectors;
  std::set<int> sessions;
  for (std::size_t k = 0; k < plan.size(); ++k) {
    sessions.insert(plan[k].power_session);
    if (plan[k].role == Role::validation) vectors.push_back(k);
  }
  p.validated = !vectors.empty();
  if (!p.validated) return p;

  // The parameters' noise, Type A only: the bench's own comparison does not see the
  // station's terms (the same coils made the fit's fields and the vectors).
  std::vector<CovarianceComponent> noise_parts;
  for (const auto& c : expected.components)
    if (c.type == 'A' && !spread_based(c)) noise_parts.push_back(c);
  FitOptions bare;
  bare.estimator = options.estimator;
  const Mat3 gain2 = noise.A.inverse().cwiseAbs2();
  std::vector<Vec3> var(vectors.size(), Vec3::Zero());
  for (std::size_t n = 0; n < vectors.size(); ++n) {
    const PlannedDwell& d = plan[vectors[n]];
    const auto J = correction_jacobian(expected.calibration, noise.A * d.applied_nT);
    const Vec3 sem2 = dwell_mean_variance(noise, d.samples);
    for (int c = 0; c < 3; ++c) {
      for (const auto& t : project(J[static_cast<std::size_t>(c)], noise_parts))
        var[n](c) += t.determined ? t.variance : 0.0;
      var[n](c) += gain2.row(c).dot(sem2);
    }
    const Vec3 floor =
        gain2 * (Vec3::Constant(noise.session_sigma_nT * noise.session_sigma_nT) + sem2);
    p.floor_rms_nT += floor;
  }
  // How each power session's offset reaches each vector: the fit and the correction are linear
  // in the data, so a unit offset of one session on one axis gives the coefficients.
  const FitResult base = fit(model, expected_run(plan, noise, {}), bare);
  for (int s : sessions)
    for (int i = 0; i < 3; ++i) {
      std::map<int, Vec3> unit{{s, Vec3::Unit(i)}};
      const FitResult shifted = fit(model, expected_run(plan, noise, unit), bare);
      for (std::size_t n = 0; n < vectors.size(); ++n) {
        const PlannedDwell& d = plan[vectors[n]];
        const Vec3 W = noise.A * d.applied_nT;
        const Vec3 Ws = d.power_session == s ? Vec3(W + Vec3::Unit(i)) : W;
        const Vec3 c = shifted.calibration.correct(Ws) - base.calibration.correct(W);
        var[n] += noise.session_sigma_nT * noise.session_sigma_nT * c.cwiseAbs2();
      }
    }
  const double nv = static_cast<double>(vectors.size());
  Vec3 mean = Vec3::Zero();
  for (const Vec3& v : var) mean += v;
  p.validation_rms_nT = (mean / nv).cwiseSqrt();
  p.floor_rms_nT = (p.floor_rms_nT / nv).cwiseSqrt();
  return p;
}

}  // namespace hb::calib
