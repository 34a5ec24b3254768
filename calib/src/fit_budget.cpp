// The uncertainty budget's sources common to the models (docs/calibration.md "Uncertainty
// budget") and the 1σ figures from it.
#include <algorithm>
#include <cmath>
#include <map>
#include <optional>
#include <string>
#include <utility>

#include <Eigen/Geometry>

#include "fit_parts.hpp"

namespace hb::calib::fit_detail {

namespace {

void add_rank_one(CovarianceComponent& c, const ParamVector& J, double variance) {
  c.covariance += variance * J * J.transpose();
}

std::vector<int> touched(const ParamVector& J) {
  std::vector<int> out;
  for (int p = 0; p < kParameters; ++p)
    if (J(p) != 0.0) out.push_back(p);
  return out;
}

}  // namespace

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
    if (s.z.K > 1) b0.group = kSessionSpreadGroup;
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
    if (rep_type == 'A') c.group = kSessionSpreadGroup;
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
  // The field at the sensor differs from the coils' centre field by a relative ε_j per coil
  // axis (the field's non-uniformity over the sensor's volume and where it sits), and the coil
  // constant has drifted since the reference measured it: both scale the applied field of axis
  // j as the coil constant does.
  const std::pair<double, const char*> scales[] = {
      {station.homogeneity_rel, "field homogeneity and position "},
      {station.coil_drift_rel, "coil-constant drift "}};
  for (const auto& [rel, name] : scales)
    if (rel > 0.0)
      for (int j = 0; j < 3; ++j) {
        CovarianceComponent c = component(std::string(name) + axis_name(j), 'B');
        ParamVector J = ParamVector::Zero();
        for (int i = 0; i < 3; ++i) J(index_A(i, j)) = s.A(i, j);
        add_rank_one(c, J, rel * rel);
        r.components.push_back(c);
      }
  // The sensor mounted turned by a small rotation ω about the coil axes sees (I + [ω]×)B, so
  // the fitted A is A(I + [ω]×): a turn about axis m moves column l of A by A·(e_m × e_l).
  // Unlike the coils' own orthogonality, this error is the DUT's: it enters A's off-diagonal
  // elements at about a_ii·u, and a user who mounts the sensor again meets it anew.
  if (station.mounting_alignment_deg > 0.0) {
    const double u = station.mounting_alignment_deg / 180.0 * 3.14159265358979323846;
    for (int m = 0; m < 3; ++m) {
      CovarianceComponent c =
          component(std::string("mounting alignment about ") + axis_name(m), 'B');
      ParamVector J = ParamVector::Zero();
      for (int l = 0; l < 3; ++l) {
        const Vec3 em = Vec3::Unit(m), el = Vec3::Unit(l);
        const Vec3 turned = em.cross(el);
        for (int i = 0; i < 3; ++i) J(index_A(i, l)) = s.A.row(i).dot(turned);
      }
      add_rank_one(c, J, u * u);
      r.components.push_back(c);
    }
  }
  // Until the sensor has a thermal calibration, a reading taken at another temperature than the
  // calibration's carries the sensor's temperature coefficients: its gain (row i of A) and its
  // offset (B0_i) move, independently per sensor axis.
  if (station.temperature_scale_rel > 0.0)
    for (int i = 0; i < 3; ++i) {
      CovarianceComponent c = component(std::string("temperature: gain ") + axis_name(i), 'B');
      ParamVector J = ParamVector::Zero();
      for (int l = 0; l < 3; ++l) J(index_A(i, l)) = s.A(i, l);
      add_rank_one(c, J, station.temperature_scale_rel * station.temperature_scale_rel);
      r.components.push_back(c);
    }
  if (station.temperature_offset_nT > 0.0)
    for (int i = 0; i < 3; ++i) {
      CovarianceComponent c = component(std::string("temperature: offset ") + axis_name(i), 'B');
      ParamVector J = ParamVector::Zero();
      J(index_B0(i)) = 1.0;
      add_rank_one(c, J, station.temperature_offset_nT * station.temperature_offset_nT);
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

}  // namespace hb::calib::fit_detail
