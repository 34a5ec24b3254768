// Monte-Carlo over seeds of recipes/coil-system.json on the in-process simulated cage (docs/
// cage.md, the budget): each seed draws the reference magnetometer's own calibration error from
// what its certificate states (an offset and a scale error, each of standard uncertainty U/2 at
// the sweep's largest field) besides the noise of every reading, and the expanded uncertainty
// of each of the 12 results (K and B_ambient) must cover the hidden truth 95 % of the time.
#include <gtest/gtest.h>

#include <cmath>
#include <random>
#include <string>

#include "db_fixture.hpp"
#include "hb/app/coil_calibration.hpp"

namespace hb::test {
namespace {

constexpr int kSeeds = 100;
constexpr double kCoverage = 0.95;
constexpr double kReferenceU_nT = 2.5;  // the certificate's, k = 2
constexpr double kMaxCurrent_A = 1.0;   // the shipped recipe's sweep
constexpr double kK[3][3] = {
    {91350.0, 420.0, -310.0}, {250.0, 88650.0, 380.0}, {-180.0, 520.0, 91300.0}};
constexpr double kAmbient[3] = {18500.0, -2400.0, 44300.0};

std::string triple(const double (&v)[3]) {
  return "[" + std::to_string(v[0]) + ", " + std::to_string(v[1]) + ", " + std::to_string(v[2]) +
         "]";
}

app::Configuration seeded_cage(std::uint64_t seed) {
  // The reference's error, drawn as its certificate describes it: the largest field the sweep
  // makes on axis i is |a_i| + max_j |K_ij|·I_max.
  std::mt19937_64 rng(seed * 0x9E3779B97F4A7C15ull + 1);
  std::normal_distribution<double> unit(0.0, 1.0);
  const double u = kReferenceU_nT / 2.0;
  double offset[3], scale[3];
  for (int i = 0; i < 3; ++i) {
    double column = 0.0;
    for (int j = 0; j < 3; ++j) column = std::max(column, std::abs(kK[i][j]));
    offset[i] = u * unit(rng);
    scale[i] = u / (std::abs(kAmbient[i]) + column * kMaxCurrent_A) * unit(rng);
  }
  const std::string text =
      R"({"coil": "sim-supplies", "magnetometer": "sim", "reference_magnetometer": "sim",
          "sim": {"seed": )" +
      std::to_string(seed) + R"(, "cage": {"coil_matrix_nT_per_A": [)" + triple(kK[0]) + ", " +
      triple(kK[1]) + ", " + triple(kK[2]) + R"(], "ambient_nT": )" + triple(kAmbient) +
      R"(}, "reference": {"noise_nT": 0.2, "offset_nT": )" + triple(offset) +
      R"(, "scale_error_rel": )" + triple(scale) +
      R"(}}, "station": {"reference_magnetometer": {"certificate": "REF-MC", "U_nT": )" +
      std::to_string(kReferenceU_nT) + R"(, "due": "2099-01-01"}}})";
  return app::configuration_from_json(common::parse_json(text, "mc.json"), "mc.json");
}

struct Tally {
  int covered = 0, n = 0;
  void add(bool c) {
    covered += c;
    ++n;
  }
  double fraction() const { return static_cast<double>(covered) / n; }
};

TEST(CoilSystemCoverage, TheExpandedUncertaintyCoversTheHiddenTruth95PercentOfTheTime) {
  db::test::TempDir dir;
  const auto recipe =
      app::load_coil_system_recipe(std::string(HB_SOURCE_DIR) + "/recipes/coil-system.json");
  ASSERT_EQ(recipe.sweep.max_current_A, kMaxCurrent_A);
  Tally diagonal, coupling, ambient, all;
  for (int seed = 1; seed <= kSeeds; ++seed) {
    app::CoilRun run;
    run.config = seeded_cage(static_cast<std::uint64_t>(seed));
    run.db_path = dir.file("mc.db");
    const auto end = app::run_coil_system_recipe(recipe, run, nullptr, nullptr);
    const auto& d = end.coil_system;
    const auto& U = d["expanded_uncertainties"];
    for (int i = 0; i < 3; ++i) {
      for (int j = 0; j < 3; ++j) {
        const bool c = std::abs(d["matrix_nT_per_A"][i][j].get<double>() - kK[i][j]) <=
                       U["matrix_nT_per_A"][i][j].get<double>();
        (i == j ? diagonal : coupling).add(c);
        all.add(c);
      }
      const bool c = std::abs(d["ambient_nT"][i].get<double>() - kAmbient[i]) <=
                     U["ambient_nT"][i].get<double>();
      ambient.add(c);
      all.add(c);
    }
  }
  RecordProperty("coverage_all", std::to_string(all.fraction()));
  RecordProperty("coverage_diagonal", std::to_string(diagonal.fraction()));
  RecordProperty("coverage_coupling", std::to_string(coupling.fraction()));
  RecordProperty("coverage_ambient", std::to_string(ambient.fraction()));
  // The 12 results of a seed are independent draws (each row's noise, each axis's reference
  // error), so `all` is binomial over 1200 trials: σ = √(0.95·0.05/1200) = 0.63 %, and the
  // ±3 % asked of it is 4.8 σ. Each family alone within 4 of its own binomial σ.
  const auto sigma = [](const Tally& t) { return std::sqrt(kCoverage * (1 - kCoverage) / t.n); };
  ASSERT_LE(4.0 * sigma(all), 0.03);
  EXPECT_NEAR(all.fraction(), kCoverage, 0.03);
  EXPECT_NEAR(diagonal.fraction(), kCoverage, 4.0 * sigma(diagonal));
  EXPECT_NEAR(coupling.fraction(), kCoverage, 4.0 * sigma(coupling));
  EXPECT_NEAR(ambient.fraction(), kCoverage, 4.0 * sigma(ambient));
}

}  // namespace
}  // namespace hb::test
