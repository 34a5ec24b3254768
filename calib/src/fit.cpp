#include "hb/calib/fit.hpp"

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdio>
#include <functional>
#include <limits>
#include <map>
#include <set>
#include <string>
#include <utility>

#include <Eigen/Cholesky>

#include "hb/calib/design.hpp"

namespace hb::calib {
namespace {

constexpr double kInf = std::numeric_limits<double>::infinity();
// A step whose leverage is this close to 1 determines its own prediction: its
// leave-one-out error is unbounded (reported as +inf, never NaN).
constexpr double kMinOneMinusLeverage = 1e-12;

std::string where(const Observation& o) {
  char text[96];
  std::snprintf(text, sizeof text, "step at (%g, %g, %g) nT", o.applied_nT.x(), o.applied_nT.y(),
                o.applied_nT.z());
  return text;
}

void require_usable(const Observation& o) {
  const StepStats& s = o.stats;
  if (s.n == 0) throw CalibError(where(o) + ": no valid sample");
  if (!o.applied_nT.allFinite() || !s.mean_nT.allFinite() || !s.sem_nT.allFinite() ||
      (s.sem_nT.array() < 0.0).any()) {
    throw CalibError(where(o) + ": non-finite field, mean or standard error");
  }
}

// A zero-field mean: one power session's (paper eq. 1–3), or the dwells of one group.
struct SessionMean {
  Vec3 weighted_sum_nT = Vec3::Zero();
  Vec3 var_of_sum = Vec3::Zero();  // Σ n_k² sem_k²
  double n = 0.0;
  int first_step = -1;
  Vec3 mean() const { return weighted_sum_nT / n; }
  Vec3 sem() const { return var_of_sum.cwiseSqrt() / n; }
  void add(const Observation& o) {
    // Dwells of one session are one average, weighted by their sample counts.
    const double k = static_cast<double>(o.stats.n);
    weighted_sum_nT += k * o.stats.mean_nT;
    var_of_sum += (k * k) * o.stats.sem_nT.cwiseAbs2();
    n += k;
    if (first_step < 0) first_step = o.step;
  }
};

struct ZeroField {
  Vec3 B0_nT = Vec3::Zero();
  Vec3 B0_sigma_nT = Vec3::Zero();
  std::vector<Vec3> session_means_nT;
  Vec3 spread_sd_nT = Vec3::Zero();
  std::size_t n_steps = 0;
  std::size_t K = 0;                            // sessions
  double single_n = 0.0;                        // samples of the one session when K == 1
  std::map<int, SessionMean> by_power_session;  // for referencing the sweeps
};

// Paper eq. 1–3 and Fig. 1: each session's mean, then the mean of the session means. The
// session-referenced estimator groups the dwells by the power session they ran in (dwells
// of one power-up share its offset, whatever their zero-field block said); the paper's groups
// them by their zero-field session number.
ZeroField zero_field(const std::vector<Observation>& observations, bool by_power_session) {
  std::vector<SessionMean> sessions;
  std::map<std::pair<int, int>, std::size_t> index_of;
  ZeroField z;
  for (const Observation& o : observations) {
    if (o.role != Role::zero_field) continue;
    require_usable(o);
    if (!o.applied_nT.isZero(0.0)) throw CalibError("zero-field " + where(o) + " is not at 0");
    if (o.power_session >= 0) z.by_power_session[o.power_session].add(o);
    std::optional<std::pair<int, int>> key;
    if (by_power_session && o.power_session >= 0)
      key = {0, o.power_session};
    else if (o.session >= 0)
      key = {1, o.session};
    std::size_t k = sessions.size();
    if (key) {
      const auto [it, inserted] = index_of.try_emplace(*key, k);
      k = it->second;
      if (inserted) sessions.emplace_back();
    } else {
      sessions.emplace_back();
    }
    sessions[k].add(o);
    ++z.n_steps;
  }
  z.K = sessions.size();
  if (sessions.empty()) return z;
  for (const SessionMean& s : sessions) z.session_means_nT.push_back(s.mean());
  const double ns = static_cast<double>(sessions.size());
  for (const Vec3& m : z.session_means_nT) z.B0_nT += m;
  z.B0_nT /= ns;
  if (sessions.size() > 1) {
    Vec3 ss = Vec3::Zero();
    for (const Vec3& m : z.session_means_nT) ss += (m - z.B0_nT).cwiseAbs2();
    z.spread_sd_nT = (ss / (ns - 1.0)).cwiseSqrt();
    // The spread contains the power-up offsets as well as the noise of each mean. Of a few
    // sessions it can come out below that noise (two equal means of quantised readings give
    // 0), and B0 is never known better than its means' noise: σ(B0) is at least √Σ sem²/K.
    Vec3 noise_var = Vec3::Zero();
    for (const SessionMean& s : sessions) noise_var += s.sem().cwiseAbs2();
    z.B0_sigma_nT = (z.spread_sd_nT.cwiseAbs2() / ns).cwiseMax(noise_var / (ns * ns)).cwiseSqrt();
  } else {
    z.B0_sigma_nT = sessions[0].sem();
    z.single_n = sessions[0].n;
  }
  return z;
}

// A field-on dwell of a fit and what its y was referenced to.
struct Point {
  const Observation* o = nullptr;
  // The zero-field mean of its own power session (session-referenced), else B0 or nothing.
  bool session_referenced = false;
  Vec3 reference_nT = Vec3::Zero();
  // The standard error its weight comes from: the dwell's own, but see settle_zero_sems.
  Vec3 sem_nT = Vec3::Zero();
};

CovarianceComponent component(std::string source, char type, double dof = kInfiniteDof) {
  CovarianceComponent c;
  c.source = std::move(source);
  c.type = type;
  c.dof = dof;
  return c;
}

// Points are weighted by 1/sem² only when every point has a standard error on every axis
// from at least kMinSamplesForWeights samples; otherwise the noise is taken as unknown
// (design.hpp says why the limit).
// A standard error this small against its mean is rounding in the mean's arithmetic over
// readings that were all the same (1293.333… repeated), not a measured noise: it counts as 0.
bool sem_known(const Point& p, int axis) {
  return p.sem_nT(axis) > 1e-9 * std::max(1.0, std::abs(p.o->stats.mean_nT(axis)));
}

bool all_sems_usable(const std::vector<Point>& points) {
  for (const Point& p : points) {
    if (p.o->stats.n < kMinSamplesForWeights) return false;
    for (int i = 0; i < 3; ++i)
      if (!sem_known(p, i)) return false;
  }
  return true;
}

// A dwell whose readings on an axis were all one count has a standard error of 0 there: a
// quiet, quantised sensor, not a perfect one. Weighted by 1/0 it would take its line over, and
// taken as "no noise known" it would switch every line to unweighted; it is weighted instead
// with the median of the other points' standard errors on that axis (same sensor, same
// noise), and said so. Only where such points are the exception: when most of an axis's
// standard errors are 0, the sensor is quieter than a count and its noise is not known from
// the dwells (the lines then go unweighted, and two-level lines are not determined).
void settle_zero_sems(std::vector<Point>& points, std::vector<Diagnostic>& diagnostics) {
  for (int i = 0; i < 3; ++i) {
    std::vector<double> positive;
    for (const Point& p : points)
      if (p.o->stats.n >= kMinSamplesForWeights && p.sem_nT(i) > 0.0)
        positive.push_back(p.sem_nT(i));
    if (positive.empty()) continue;
    std::sort(positive.begin(), positive.end());
    const std::size_t m = positive.size() / 2;
    const double median =
        positive.size() % 2 == 1 ? positive[m] : 0.5 * (positive[m - 1] + positive[m]);
    for (Point& p : points) {
      if (p.o->stats.n < kMinSamplesForWeights || sem_known(p, i)) continue;
      p.sem_nT(i) = median;
      char text[200];
      std::snprintf(text, sizeof text,
                    "step %d: every reading on axis %s was the same count (standard error 0); "
                    "weighted with the other points' median standard error, %.3g nT",
                    p.o->step, axis_name(i), median);
      diagnostics.push_back({"zero_sem", text, p.o->step});
    }
  }
}

// A weighted least-squares problem y = X·θ on the dwells of one line (paper) or of one output
// axis (affine), kept with its solution operator L = (XᵀWX)⁻¹XᵀW: every source of
// uncertainty that moves the points' y by δy moves θ by L·δy.
struct LsProblem {
  Eigen::MatrixXd L;          // p × n
  Eigen::MatrixXd cov;        // p × p, scaled
  Eigen::VectorXd theta;      // p
  Eigen::VectorXd residuals;  // n
  Eigen::VectorXd loo;        // n, leave-one-out residuals
  double scale = 1.0;         // +inf: not determined
  double dof = kInfiniteDof;  // of cov
  bool scaled_for_misfit = false;
  double chi2 = 0.0;
};

// Weighted: covariance (XᵀWX)⁻¹, exact when the sems are; its dof are then those of the sems
// (Welch–Satterthwaite over the points, N_k − 1 each). `misfit_scaling` (the paper lines)
// scales it by the reduced χ² only when χ² exceeds its expectation by 3σ (dof + 3√(2·dof)), a
// misfit the sems do not explain: scaling whenever χ²/dof > 1 would inflate σ by ~8 % on
// average for a 10-level line with exact sems. `always_scale` (affine, whose pooled single-
// and multi-axis dwells meet the paper's b switching on per axis) scales by χ²/(n − p)
// always. Scaled or unweighted, the dof are n − p; unweighted with n = p: unknown (+inf).
LsProblem solve_ls(const Eigen::MatrixXd& X, const Eigen::VectorXd& y, const Eigen::VectorXd& w,
                   const std::vector<double>& sample_dof, bool weighted, bool always_scale) {
  const Eigen::Index n = X.rows(), p = X.cols();
  LsProblem r;
  const Eigen::MatrixXd G = X.transpose() * w.asDiagonal() * X;
  const Eigen::MatrixXd Ginv = G.ldlt().solve(Eigen::MatrixXd::Identity(p, p));
  r.L = Ginv * X.transpose() * w.asDiagonal();
  r.theta = r.L * y;
  r.residuals = y - X * r.theta;
  r.chi2 = (w.array() * r.residuals.array().square()).sum();
  r.loo.resize(n);
  for (Eigen::Index k = 0; k < n; ++k) {
    const double h = w(k) * (X.row(k) * Ginv * X.row(k).transpose()).value();
    r.loo(k) = 1.0 - h > kMinOneMinusLeverage ? r.residuals(k) / (1.0 - h) : kInf;
  }
  const double dof = static_cast<double>(n - p);
  if (weighted) {
    const bool misfit = dof > 0.0 && r.chi2 > dof + 3.0 * std::sqrt(2.0 * dof);
    if (dof > 0.0 && (always_scale || misfit)) {
      r.scale = r.chi2 / dof;
      r.dof = dof;
      r.scaled_for_misfit = misfit;
    } else {
      // Welch–Satterthwaite over the points for each parameter; the smallest is kept.
      for (Eigen::Index m = 0; m < p; ++m) {
        double var = 0.0, ws = 0.0;
        for (Eigen::Index k = 0; k < n; ++k) {
          const double t = r.L(m, k) * r.L(m, k) / w(k);
          var += t;
          ws += t * t / sample_dof[static_cast<std::size_t>(k)];
        }
        if (ws > 0.0) r.dof = std::min(r.dof, var * var / ws);
      }
    }
  } else {
    r.scale = dof > 0.0 ? r.chi2 / dof : kInf;
    r.dof = dof;
  }
  // inf·0 would be NaN: an unknown scale leaves exact zeros at zero.
  r.cov = Ginv.unaryExpr([&](double c) { return c == 0.0 ? 0.0 : r.scale * c; });
  return r;
}

double rms(double sum_of_squares, double count) {
  return count > 0.0 ? std::sqrt(sum_of_squares / count) : 0.0;
}

// The recipe check and the fit refuse the same designs (design.hpp).
void require_design(Model model, const std::vector<Observation>& observations) {
  std::vector<DesignPoint> points;
  for (const Observation& o : observations) {
    DesignPoint p;
    p.role = o.role;
    p.applied_nT = o.applied_nT;
    points.push_back(p);
  }
  if (const auto why = design_shortfall(model, points))
    throw CalibError(std::string(to_string(model)) + ": " + *why);
}

// What the models share once their LS problems are solved: turning a perturbation of the
// points' y (one Vec3 per point, per output axis) into a perturbation of θ.
class Propagator {
 public:
  virtual ~Propagator() = default;
  virtual ParamVector propagate(const std::vector<Vec3>& dy, const Vec3& dB0_slot) const = 0;
};

// Paper: line (i, j) over the points of sweep j; θ(b_ij, a_ij) = L_ij · y.
class LinePropagator final : public Propagator {
 public:
  LinePropagator(const std::array<std::vector<std::size_t>, 3>& sweep_points,
                 const std::array<std::array<LsProblem, 3>, 3>& lines)
      : sweep_points_(sweep_points), lines_(lines) {}
  ParamVector propagate(const std::vector<Vec3>& dy, const Vec3& dB0) const override {
    ParamVector J = ParamVector::Zero();
    for (int i = 0; i < 3; ++i) J(index_B0(i)) = dB0(i);
    for (int j = 0; j < 3; ++j) {
      const auto& pts = sweep_points_[static_cast<std::size_t>(j)];
      for (int i = 0; i < 3; ++i) {
        Eigen::VectorXd d(static_cast<Eigen::Index>(pts.size()));
        for (std::size_t k = 0; k < pts.size(); ++k)
          d(static_cast<Eigen::Index>(k)) = dy[pts[k]](i);
        const Eigen::VectorXd t = lines_[i][j].L * d;
        J(index_b(i, j)) = t(0);
        J(index_A(i, j)) = t(1);
      }
    }
    return J;
  }

 private:
  const std::array<std::vector<std::size_t>, 3>& sweep_points_;
  const std::array<std::array<LsProblem, 3>, 3>& lines_;
};

// Affine: output axis i over every point; θ(o_i, M_i·) = L_i · y, o in the B0 slots.
class AffinePropagator final : public Propagator {
 public:
  explicit AffinePropagator(const std::array<LsProblem, 3>& axes) : axes_(axes) {}
  ParamVector propagate(const std::vector<Vec3>& dy, const Vec3& dB0) const override {
    ParamVector J = ParamVector::Zero();
    for (int i = 0; i < 3; ++i) {
      Eigen::VectorXd d(static_cast<Eigen::Index>(dy.size()));
      for (std::size_t k = 0; k < dy.size(); ++k) d(static_cast<Eigen::Index>(k)) = dy[k](i);
      const Eigen::VectorXd t = axes_[static_cast<std::size_t>(i)].L * d;
      J(index_B0(i)) = t(0) + dB0(i);
      for (int c = 0; c < 3; ++c) J(index_A(i, c)) = t(1 + c);
    }
    return J;
  }

 private:
  const std::array<LsProblem, 3>& axes_;
};

void add_rank_one(CovarianceComponent& c, const ParamVector& J, double variance) {
  c.covariance += variance * J * J.transpose();
}

std::vector<int> touched(const ParamVector& J) {
  std::vector<int> out;
  for (int p = 0; p < kParameters; ++p)
    if (J(p) != 0.0) out.push_back(p);
  return out;
}

std::string where_step(const Observation& o) {
  return o.step >= 0 ? "step " + std::to_string(o.step) + " " + where(o) : where(o);
}

// The budget's sources common to the models (docs/calibration.md "Uncertainty budget"): the
// zero-field sessions, the session offsets of points referenced to B0, the session
// references of the others, and the station's Type-B terms. `b0_weight_in_y` is how y of a
// point depends on B0: −1 for a paper line referenced to B0 (y = W − B0), +1 for an affine
// point referenced to its session (y = W − m_s + B0), else 0. `b0_slot` is 1 when the first
// three parameters are B0 itself (paper), 0 when they are a fitted offset (affine).
struct Sources {
  const ZeroField& z;
  const std::vector<Point>& points;
  const Propagator& prop;
  std::function<double(const Point&)> b0_weight_in_y;
  double b0_slot;
  const Mat3& A;
  const FitOptions& options;
};

void add_common_components(const Sources& s, FitResult& r) {
  const std::size_t n = s.points.size();
  const double K = static_cast<double>(s.z.K);
  const auto& station = s.options.station;
  const std::optional<double> assumed = station.sensor_repeatability_nT;
  // The power-up repeatability σ², per axis: the sessions' spread (K − 1 dof), else the
  // station's figure (Type B), else unknown.
  std::optional<Vec3> rep_var;
  double rep_dof = kInfiniteDof;
  char rep_type = 'B';
  if (s.z.K > 1) {
    rep_var = s.z.spread_sd_nT.cwiseAbs2();
    rep_dof = K - 1.0;
    rep_type = 'A';
  } else if (assumed) {
    rep_var = Vec3::Constant(*assumed * *assumed);
  }
  if (rep_var) r.repeatability_sd_nT = rep_var->cwiseSqrt();
  r.repeatability_dof = rep_dof;

  if (s.z.K > 0) {
    // B0's own error. Over K > 1 sessions: s²/K with K − 1 dof. One session: its mean's sem
    // (N − 1 dof), and the power-up offset it drew, which only a repeatability can give.
    CovarianceComponent b0 =
        component("zero-field sessions", 'A', K > 1 ? K - 1.0 : std::max(1.0, s.z.single_n - 1.0));
    CovarianceComponent drawn =
        component("power-up offset of the one zero-field session", rep_type, rep_dof);
    for (int i = 0; i < 3; ++i) {
      std::vector<Vec3> dy(n, Vec3::Zero());
      for (std::size_t k = 0; k < n; ++k) dy[k](i) = s.b0_weight_in_y(s.points[k]);
      Vec3 slot = Vec3::Zero();
      slot(i) = s.b0_slot;
      const ParamVector J = s.prop.propagate(dy, slot);
      add_rank_one(b0, J, s.z.B0_sigma_nT(i) * s.z.B0_sigma_nT(i));
      if (s.z.K == 1) {
        if (rep_var)
          add_rank_one(drawn, J, (*rep_var)(i));
        else
          for (int p : touched(J)) drawn.undetermined.push_back(p);
      }
    }
    r.components.push_back(b0);
    if (s.z.K == 1) r.components.push_back(drawn);
  }

  // Points referenced to B0 (or to nothing) carry their power session's offset: one draw per
  // session, common to all its points.
  std::map<int, std::vector<std::size_t>> unreferenced;
  for (std::size_t k = 0; k < n; ++k)
    if (!s.points[k].session_referenced) unreferenced[s.points[k].o->power_session].push_back(k);
  for (const auto& [session, members] : unreferenced) {
    CovarianceComponent c =
        component("power-up offset of the session of the field-on dwells", rep_type, rep_dof);
    if (session >= 0) c.source += " (power session " + std::to_string(session) + ")";
    for (int i = 0; i < 3; ++i) {
      std::vector<Vec3> dy(n, Vec3::Zero());
      for (std::size_t k : members) dy[k](i) = 1.0;
      const ParamVector J = s.prop.propagate(dy, Vec3::Zero());
      if (rep_var)
        add_rank_one(c, J, (*rep_var)(i));
      else
        for (int p : touched(J)) c.undetermined.push_back(p);
    }
    r.components.push_back(c);
  }

  // Each session reference m_s: its noise moves the points of that session. It also moves B0
  // by 1/K, but B0's own term already holds the noise of every session mean (its spread, or
  // the one session's sem), so that part is not counted twice; leaving out the covariance it
  // makes with B0 (negative, −sem²/K) errs on the safe side.
  std::map<int, std::vector<std::size_t>> referenced;
  for (std::size_t k = 0; k < n; ++k)
    if (s.points[k].session_referenced) referenced[s.points[k].o->power_session].push_back(k);
  for (const auto& [session, members] : referenced) {
    const SessionMean& m = s.z.by_power_session.at(session);
    CovarianceComponent c = component("zero-field mean of power session " + std::to_string(session),
                                      'A', std::max(1.0, m.n - 1.0));
    const Vec3 sem = m.sem();
    for (int i = 0; i < 3; ++i) {
      std::vector<Vec3> dy(n, Vec3::Zero());
      for (std::size_t k : members) dy[k](i) = -1.0;
      add_rank_one(c, s.prop.propagate(dy, Vec3::Zero()), sem(i) * sem(i));
    }
    r.components.push_back(c);
  }

  // Type B. A coil-constant error ε_j scales the field of coil axis j, so the fitted column
  // j of A is A_·j(1 + ε_j); intercepts and offsets do not move.
  if (station.coil_constant_rel > 0.0)
    for (int j = 0; j < 3; ++j) {
      CovarianceComponent c = component(std::string("coil constant ") + axis_name(j), 'B');
      ParamVector J = ParamVector::Zero();
      for (int i = 0; i < 3; ++i) J(index_A(i, j)) = s.A(i, j);
      add_rank_one(c, J, station.coil_constant_rel * station.coil_constant_rel);
      r.components.push_back(c);
    }
  // A coil pair (j, k) off 90° by α: each axis is taken tilted by α/2 toward the other (the
  // coil frame is the reference, so only the angle between its axes is an error), the
  // applied field is (I + Θ)B with Θ_jk = Θ_kj = α/2, and the fitted A is A(I + Θ).
  if (station.orthogonality_deg > 0.0) {
    const double u = station.orthogonality_deg / 180.0 * 3.14159265358979323846;
    for (int p = 0; p < 3; ++p) {
      const int j = (p + 1) % 3, k = (p + 2) % 3;
      CovarianceComponent c =
          component(std::string("orthogonality of coil axes ") + axis_name(j) + axis_name(k), 'B');
      ParamVector J = ParamVector::Zero();
      for (int i = 0; i < 3; ++i) {
        J(index_A(i, k)) += s.A(i, j) / 2.0;
        J(index_A(i, j)) += s.A(i, k) / 2.0;
      }
      add_rank_one(c, J, u * u);
      r.components.push_back(c);
    }
  }
  // A residual field r_m at every setpoint: the zero-field means and B0 move by A·r, the
  // session references and B0 with them, so the intercepts b do not; the offset does.
  if (station.residual_field_nT > 0.0)
    for (int m = 0; m < 3; ++m) {
      CovarianceComponent c = component(std::string("residual field ") + axis_name(m), 'B');
      ParamVector J = ParamVector::Zero();
      for (int i = 0; i < 3; ++i) J(index_B0(i)) = s.A(i, m);
      add_rank_one(c, J, station.residual_field_nT * station.residual_field_nT);
      r.components.push_back(c);
    }
  // The reference magnetometer: each applied field is known to u per axis, independently
  // from dwell to dwell, so every point's W is off by A·η (an error in the regressor).
  if (station.reference_magnetometer_nT > 0.0) {
    CovarianceComponent c = component("reference magnetometer", 'B');
    const double u2 = station.reference_magnetometer_nT * station.reference_magnetometer_nT;
    for (std::size_t k = 0; k < n; ++k)
      for (int m = 0; m < 3; ++m) {
        std::vector<Vec3> dy(n, Vec3::Zero());
        dy[k] = s.A.col(m);
        add_rank_one(c, s.prop.propagate(dy, Vec3::Zero()), u2);
      }
    r.components.push_back(c);
  }
}

// The 1σ figures of FitResult: square roots of the determined total.
void set_sigmas(FitResult& r, bool has_b) {
  const ParamCovariance C = total_covariance(r.components);
  for (int i = 0; i < 3; ++i) {
    r.B0_sigma_nT(i) = std::sqrt(C(index_B0(i), index_B0(i)));
    double row = 0.0;
    for (int j = 0; j < 3; ++j) {
      r.A_sigma(i, j) = std::sqrt(C(index_A(i, j), index_A(i, j)));
      if (has_b) r.b_ij_sigma_nT(i, j) = std::sqrt(C(index_b(i, j), index_b(i, j)));
      for (int l = 0; l < 3; ++l) row += C(index_b(i, j), index_b(i, l));
    }
    if (has_b) r.b_sigma_nT(i) = std::sqrt(std::max(0.0, row));
  }
}

void pool_noise(FitResult& r, const std::vector<Observation>& observations) {
  Vec3 ss = Vec3::Zero();
  double dof = 0.0;
  for (const Observation& o : observations) {
    if (o.role != Role::zero_field && o.role != Role::fit) continue;
    if (o.stats.n < 2) continue;
    const double d = static_cast<double>(o.stats.n - 1);
    ss += d * o.stats.sd_nT.cwiseAbs2();
    dof += d;
  }
  r.sample_sd_dof = dof;
  if (dof > 0.0) r.sample_sd_nT = (ss / dof).cwiseSqrt();
}

// Dwells at the same field in the same power session must agree within their noise: a
// difference beyond 4σ after a sweep has come back (an up-down sweep) is hysteresis, or drift.
void check_repeats(const std::vector<Observation>& observations, FitResult& r) {
  std::vector<const Observation*> fit;
  for (const Observation& o : observations)
    if (o.role == Role::fit && !o.applied_nT.isZero(0.0)) fit.push_back(&o);
  for (std::size_t a = 0; a < fit.size(); ++a)
    for (std::size_t b = a + 1; b < fit.size(); ++b) {
      const Observation& x = *fit[a];
      const Observation& y = *fit[b];
      if (x.applied_nT != y.applied_nT || x.power_session != y.power_session) continue;
      const Vec3 sd = (x.stats.sem_nT.cwiseAbs2() + y.stats.sem_nT.cwiseAbs2()).cwiseSqrt();
      if ((sd.array() <= 0.0).any()) continue;
      const Vec3 d = y.stats.mean_nT - x.stats.mean_nT;
      const double z = (d.array() / sd.array()).abs().maxCoeff();
      if (z <= 4.0) continue;
      char text[200];
      std::snprintf(text, sizeof text,
                    "the dwells at (%g, %g, %g) nT differ by (%.1f, %.1f, %.1f) nT, %.1f times "
                    "their noise: hysteresis or drift",
                    x.applied_nT.x(), x.applied_nT.y(), x.applied_nT.z(), d.x(), d.y(), d.z(), z);
      r.diagnostics.push_back({"hysteresis", text, y.step});
    }
}

void common_diagnostics(const ZeroField& z, const std::vector<Point>& points,
                        const FitOptions& options, FitResult& r) {
  if (z.K == 0 && !options.station.sensor_repeatability_nT) {
    r.diagnostics.push_back(
        {"no_zero_field",
         "no zero-field session: the power-up repeatability is not measured, so the expanded "
         "uncertainties of the offset and of every corrected reading are not determined",
         -1});
  }
  if (z.K == 1) {
    r.diagnostics.push_back(
        {"single_session",
         options.station.sensor_repeatability_nT
             ? "one zero-field session: the power-up repeatability is the station's figure, not "
               "measured"
             : "one zero-field session: the power-up repeatability is not measured, so B0's "
               "expanded uncertainty and that of every corrected reading are not determined "
               "(give the station's sensor_repeatability_nT, or record more sessions)",
         -1});
  }
  if (options.estimator == Estimator::session_referenced) {
    for (const Point& p : points) {
      if (p.session_referenced) continue;
      r.diagnostics.push_back(
          {"sweep_without_session_zero",
           "the field-on dwells from " + where_step(*p.o) +
               " ran in a power session without a zero-field dwell: they are referenced to B0 "
               "and carry that session's offset",
           p.o->step});
      break;
    }
  }
}

std::vector<Point> reference_points(const std::vector<const Observation*>& obs, const ZeroField& z,
                                    const FitOptions& options, const Vec3& fallback_nT) {
  std::vector<Point> points;
  for (const Observation* o : obs) {
    Point p{o, false, fallback_nT, o->stats.sem_nT};
    if (options.estimator == Estimator::session_referenced && o->power_session >= 0) {
      const auto it = z.by_power_session.find(o->power_session);
      if (it != z.by_power_session.end()) {
        p.session_referenced = true;
        p.reference_nT = it->second.mean();
      }
    }
    points.push_back(p);
  }
  return points;
}

std::vector<double> sample_dofs(const std::vector<Point>& points) {
  std::vector<double> d;
  for (const Point& p : points) d.push_back(std::max(1.0, static_cast<double>(p.o->stats.n) - 1.0));
  return d;
}

FitResult fit_paper(Model model, const std::vector<Observation>& observations,
                    const FitOptions& options) {
  require_design(model, observations);
  const bool referenced = options.estimator == Estimator::session_referenced;
  const ZeroField z = zero_field(observations, referenced);
  // Single-axis fit steps per excitation axis j: B_j ≠ 0 and the other two exactly 0.
  std::vector<const Observation*> sweep_obs;
  std::array<std::vector<std::size_t>, 3> sweep_points;
  for (const Observation& o : observations) {
    if (o.role != Role::fit) continue;
    require_usable(o);
    for (int j = 0; j < 3; ++j) {
      const int j1 = (j + 1) % 3, j2 = (j + 2) % 3;
      if (o.applied_nT(j) != 0.0 && o.applied_nT(j1) == 0.0 && o.applied_nT(j2) == 0.0) {
        sweep_points[static_cast<std::size_t>(j)].push_back(sweep_obs.size());
        sweep_obs.push_back(&o);
      }
    }
  }
  std::vector<Point> points = reference_points(sweep_obs, z, options, z.B0_nT);
  std::vector<Diagnostic> sem_notes;
  settle_zero_sems(points, sem_notes);
  const bool weighted = all_sems_usable(points);
  const std::vector<double> point_dof = sample_dofs(points);

  // The calibration is set once the lines are fitted; the budget's components come first.
  FitResult r{Calibration::affine(Vec3::Zero(), Mat3::Identity())};
  r.diagnostics = sem_notes;
  std::array<std::array<LsProblem, 3>, 3> lines;
  Mat3 A, b_ij, residual_rms;
  Vec3 ss_axis = Vec3::Zero();
  double ss_loo = 0.0, n_loo = 0.0;
  for (int j = 0; j < 3; ++j) {
    const auto& pts = sweep_points[static_cast<std::size_t>(j)];
    const auto n = static_cast<Eigen::Index>(pts.size());
    Eigen::MatrixXd X(n, 2);
    std::vector<double> dof;
    for (Eigen::Index k = 0; k < n; ++k) {
      X(k, 0) = 1.0;
      X(k, 1) = points[pts[static_cast<std::size_t>(k)]].o->applied_nT(j);
      dof.push_back(point_dof[pts[static_cast<std::size_t>(k)]]);
    }
    for (int i = 0; i < 3; ++i) {
      Eigen::VectorXd y(n), w(n);
      for (Eigen::Index k = 0; k < n; ++k) {
        const Point& p = points[pts[static_cast<std::size_t>(k)]];
        y(k) = p.o->stats.mean_nT(i) - p.reference_nT(i);
        const double sem = p.sem_nT(i);
        w(k) = weighted ? 1.0 / (sem * sem) : 1.0;
      }
      LsProblem& f = lines[i][j];
      f = solve_ls(X, y, w, dof, weighted, false);
      b_ij(i, j) = f.theta(0);
      A(i, j) = f.theta(1);
      residual_rms(i, j) = rms(f.residuals.squaredNorm(), static_cast<double>(n));
      ss_axis(i) += f.residuals.squaredNorm();
      ss_loo += f.loo.squaredNorm();
      n_loo += static_cast<double>(n);
      const std::string line = std::string("line ") + axis_name(i) + " from " + axis_name(j);
      CovarianceComponent c = component(line, 'A', f.dof);
      c.covariance(index_b(i, j), index_b(i, j)) = f.cov(0, 0);
      c.covariance(index_b(i, j), index_A(i, j)) = f.cov(0, 1);
      c.covariance(index_A(i, j), index_b(i, j)) = f.cov(1, 0);
      c.covariance(index_A(i, j), index_A(i, j)) = f.cov(1, 1);
      if (std::isinf(f.scale)) {
        // Kept infinite in the 1σ figures, as the line reports it.
        c.undetermined = {index_b(i, j), index_A(i, j)};
        r.diagnostics.push_back({"not_determined",
                                 line + ": two levels and no known noise (no sem): its "
                                        "uncertainty is not determined",
                                 -1});
      }
      if (f.scaled_for_misfit) {
        char text[160];
        std::snprintf(text, sizeof text,
                      "%s: chi2 %.1f for %d dof, beyond what the noise explains; its "
                      "uncertainty is scaled by sqrt(chi2/dof) = %.2f",
                      line.c_str(), f.chi2, static_cast<int>(n - 2), std::sqrt(f.scale));
        r.diagnostics.push_back({"lack_of_fit", text, -1});
      }
      r.components.push_back(c);
    }
  }

  r.calibration = Calibration::from_b_ij(model, z.B0_nT, b_ij, A);
  r.estimator = options.estimator;
  const LinePropagator prop(sweep_points, lines);
  add_common_components(
      {z, points, prop, [](const Point& p) { return p.session_referenced ? 0.0 : -1.0; }, 1.0, A,
       options},
      r);
  set_sigmas(r, true);
  r.session_means_nT = z.session_means_nT;
  r.session_spread_sd_nT = z.spread_sd_nT;
  r.residual_rms_nT = residual_rms;
  const double n_sweep = static_cast<double>(points.size());
  for (int i = 0; i < 3; ++i) r.residual_rms_axis_nT(i) = rms(ss_axis(i), n_sweep);
  r.loo_cv_rms_nT = rms(ss_loo, n_loo);
  r.n_steps_used = z.n_steps + points.size();
  pool_noise(r, observations);
  common_diagnostics(z, points, options, r);
  check_repeats(observations, r);
  return r;
}

// W = o + M·B over every non-zero fit step (docs/calibration.md, beyond the paper). Zero-field
// steps give no row: the paper finds the field-on offset differs from B0 (its b), so o is the
// offset of the field-on steps alone. Session-referenced, each point is first moved to the
// sessions' mean offset (W − m_s + B0). Each output axis is its own 4-parameter LS problem on
// the same design [1, B]; the axes' noises are independent, so the fit's 12×12 covariance is
// block-diagonal.
FitResult fit_affine(const std::vector<Observation>& observations, const FitOptions& options) {
  std::vector<const Observation*> steps;
  for (const Observation& o : observations) {
    if (o.role != Role::fit || o.applied_nT.isZero(0.0)) continue;
    require_usable(o);
    steps.push_back(&o);
  }
  const Eigen::Index n = static_cast<Eigen::Index>(steps.size());
  constexpr int p = 4;
  const std::string too_few =
      "affine: needs non-zero fit steps at 4 or more points not on one plane, got " +
      std::to_string(n) + " step(s)";
  if (n < p) throw CalibError(too_few);
  // Columns scaled to unit max so the rank test and (XᵀWX)⁻¹ see a design of order 1.
  Eigen::MatrixXd X(n, p);
  for (Eigen::Index k = 0; k < n; ++k) {
    X(k, 0) = 1.0;
    X.block<1, 3>(k, 1) = steps[static_cast<std::size_t>(k)]->applied_nT.transpose();
  }
  Eigen::Vector4d col_scale = Eigen::Vector4d::Ones();
  for (int c = 1; c < p; ++c) {
    const double m = X.col(c).cwiseAbs().maxCoeff();
    col_scale(c) = m > 0.0 ? 1.0 / m : 1.0;
  }
  const Eigen::MatrixXd Xs = X * col_scale.asDiagonal();
  require_design(Model::affine, observations);
  const bool referenced = options.estimator == Estimator::session_referenced;
  const ZeroField z = zero_field(observations, referenced);
  std::vector<Point> points = reference_points(steps, z, options, Vec3::Zero());
  // y = W − m_s + B0 for a session-referenced point, W for the others.
  for (Point& pt : points)
    if (pt.session_referenced) pt.reference_nT -= z.B0_nT;
  std::vector<Diagnostic> sem_notes;
  settle_zero_sems(points, sem_notes);
  const bool weighted = all_sems_usable(points);
  const std::vector<double> point_dof = sample_dofs(points);

  // The calibration is set once the three axes are fitted.
  FitResult r{Calibration::affine(Vec3::Zero(), Mat3::Identity())};
  r.diagnostics = sem_notes;
  std::array<LsProblem, 3> axes;
  Vec3 offset, rss_axis = Vec3::Zero();
  Mat3 M;
  Eigen::Matrix<double, kAffineParameters, kAffineParameters> cov;
  cov.setZero();
  double ss_loo = 0.0;
  for (int i = 0; i < 3; ++i) {
    Eigen::VectorXd w(n), y(n);
    for (Eigen::Index k = 0; k < n; ++k) {
      const Point& pt = points[static_cast<std::size_t>(k)];
      const double sem = pt.sem_nT(i);
      w(k) = weighted ? 1.0 / (sem * sem) : 1.0;
      y(k) = pt.o->stats.mean_nT(i) - pt.reference_nT(i);
    }
    LsProblem f = solve_ls(Xs, y, w, point_dof, weighted, true);
    // Back to nT units: θ = S·θ_s, L = S·L_s, C = S·C_s·S.
    f.theta = col_scale.asDiagonal() * f.theta;
    f.L = col_scale.asDiagonal() * f.L;
    f.cov = col_scale.asDiagonal() * f.cov * col_scale.asDiagonal();
    rss_axis(i) = f.residuals.squaredNorm();
    ss_loo += f.loo.squaredNorm();
    offset(i) = f.theta(0);
    M.row(i) = f.theta.tail<3>().transpose();
    CovarianceComponent c =
        component(std::string("affine fit of output ") + axis_name(i), 'A', f.dof);
    // Parameter index of o_i is i, of M_ic is 3 + 3i + c (FitResult::covariance), and
    // index_B0 / index_A in the budget.
    const std::array<int, p> idx = {i, 3 + 3 * i, 4 + 3 * i, 5 + 3 * i};
    const std::array<int, p> pidx = {index_B0(i), index_A(i, 0), index_A(i, 1), index_A(i, 2)};
    for (int a = 0; a < p; ++a)
      for (int b = 0; b < p; ++b) {
        cov(idx[a], idx[b]) = f.cov(a, b);
        c.covariance(pidx[a], pidx[b]) = f.cov(a, b);
      }
    if (std::isinf(f.scale)) c.undetermined = {pidx.begin(), pidx.end()};
    r.components.push_back(c);
    axes[static_cast<std::size_t>(i)] = std::move(f);
  }

  r.calibration = Calibration::affine(offset, M);
  r.estimator = options.estimator;
  r.covariance = cov;
  const AffinePropagator prop(axes);
  add_common_components(
      {z, points, prop, [](const Point& pt) { return pt.session_referenced ? 1.0 : 0.0; }, 0.0, M,
       options},
      r);
  set_sigmas(r, false);
  r.session_means_nT = z.session_means_nT;
  r.session_spread_sd_nT = z.spread_sd_nT;
  for (int i = 0; i < 3; ++i) r.residual_rms_axis_nT(i) = rms(rss_axis(i), static_cast<double>(n));
  r.loo_cv_rms_nT = rms(ss_loo, 3.0 * static_cast<double>(n));
  r.n_steps_used = steps.size();
  pool_noise(r, observations);
  common_diagnostics(z, points, options, r);
  check_repeats(observations, r);
  return r;
}

}  // namespace

FitResult fit(Model model, const std::vector<Observation>& observations,
              const FitOptions& options) {
  return model == Model::affine ? fit_affine(observations, options)
                                : fit_paper(model, observations, options);
}

ReadingTerms reading_terms(const FitResult& fit, const Vec3& noise_var_nT2, double noise_dof) {
  ReadingTerms t;
  t.noise_var_nT2 = noise_var_nT2;
  t.noise_dof = noise_dof;
  if (fit.repeatability_sd_nT) t.repeatability_var_nT2 = fit.repeatability_sd_nT->cwiseAbs2();
  t.repeatability_dof = fit.repeatability_dof;
  return t;
}

}  // namespace hb::calib
