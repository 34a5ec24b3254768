#include "hb/calib/noise.hpp"

#include <algorithm>
#include <cmath>

namespace hb::calib {

namespace {

constexpr std::size_t kMinAllanPairs = 8;

double median_interval(const std::vector<NoiseSeries>& sessions) {
  std::vector<double> dt;
  for (const auto& s : sessions)
    for (std::size_t k = 1; k < s.t_s.size(); ++k) dt.push_back(s.t_s[k] - s.t_s[k - 1]);
  if (dt.empty()) return 0.0;
  std::nth_element(dt.begin(), dt.begin() + static_cast<std::ptrdiff_t>(dt.size() / 2), dt.end());
  return dt[dt.size() / 2];
}

// Least-squares slope of y over t, per axis.
Vec3 slope(const NoiseSeries& s) {
  const double n = static_cast<double>(s.t_s.size());
  double mt = 0.0;
  for (double t : s.t_s) mt += t / n;
  Vec3 my = Vec3::Zero();
  for (const auto& y : s.field_nT) my += y / n;
  double stt = 0.0;
  Vec3 sty = Vec3::Zero();
  for (std::size_t k = 0; k < s.t_s.size(); ++k) {
    const double dt = s.t_s[k] - mt;
    stt += dt * dt;
    sty += dt * (s.field_nT[k] - my);
  }
  return stt > 0.0 ? Vec3(sty / stt) : Vec3::Zero();
}

}  // namespace

NoiseCharacter characterise_noise(const std::vector<NoiseSeries>& all) {
  NoiseCharacter c;
  std::vector<NoiseSeries> sessions;
  for (const auto& s : all)
    if (s.t_s.size() >= 3 && s.t_s.size() == s.field_nT.size()) sessions.push_back(s);
  c.sessions = sessions.size();
  if (sessions.empty()) return c;
  c.sample_interval_s = median_interval(sessions);

  // White σ from first differences: var(y_k+1 − y_k) = 2σ² for white noise.
  Vec3 ss = Vec3::Zero();
  double n = 0.0;
  for (const auto& s : sessions)
    for (std::size_t k = 1; k < s.field_nT.size(); ++k) {
      ss += (s.field_nT[k] - s.field_nT[k - 1]).cwiseAbs2();
      n += 1.0;
    }
  const Vec3 white_sd = (ss / (2.0 * n)).cwiseSqrt();
  c.white_nT_per_rtHz = white_sd * std::sqrt(2.0 * c.sample_interval_s);

  for (std::size_t m = 1;; m *= 2) {
    Vec3 sum = Vec3::Zero();
    std::size_t pairs = 0;
    for (const auto& s : sessions) {
      const std::size_t blocks = s.field_nT.size() / m;
      Vec3 previous = Vec3::Zero();
      for (std::size_t b = 0; b < blocks; ++b) {
        Vec3 mean = Vec3::Zero();
        for (std::size_t k = 0; k < m; ++k) mean += s.field_nT[b * m + k];
        mean /= static_cast<double>(m);
        if (b > 0) {
          sum += (mean - previous).cwiseAbs2();
          ++pairs;
        }
        previous = mean;
      }
    }
    if (pairs < kMinAllanPairs) break;
    c.allan.push_back({static_cast<double>(m) * c.sample_interval_s,
                       Vec3((sum / (2.0 * static_cast<double>(pairs))).cwiseSqrt()), pairs});
  }

  Vec3 slopes2 = Vec3::Zero();
  for (const auto& s : sessions) slopes2 += slope(s).cwiseAbs2();
  c.drift_nT_per_min = 60.0 * (slopes2 / static_cast<double>(sessions.size())).cwiseSqrt();
  return c;
}

}  // namespace hb::calib
