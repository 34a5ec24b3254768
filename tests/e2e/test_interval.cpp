// `bench interval` on a simulated history with a known drift: six calibrations of one sensor,
// 60 days apart, its offset on x moving by a known amount each time. The interval proposed is
// the time that drift takes to use up the offset's U; the certificate recommends a
// recalibration from it only when the station says so.
#include <sqlite3.h>

#include <cmath>

#include <nlohmann/json.hpp>

#include "e2e_support.hpp"

namespace hb::e2e {
namespace {

using nlohmann::json;

const std::vector<double> kB0_nT = {-622.685, 1320.20, -444.481};
constexpr int kCalibrations = 6;
constexpr double kDaysApart = 60.0;
constexpr double kDriftPerCalibration_nT = 15.0;

class Interval : public BenchTest {
 protected:
  void history(bool from_history) {
    std::string recipe = slurp(repo("recipes/quick.json"));
    recipe.replace(recipe.find("\"purpose\": \"check\""), 18, "\"purpose\": \"calibration\"");
    spit(dir_ / "quick-cal.json", recipe);
    for (int i = 0; i < kCalibrations; ++i) {
      json config = {
          {"coil", "sim"},
          {"magnetometer", "sim"},
          {"power", "coil-relay"},
          {"station", {{"recalibration_from_history", from_history}}},
          {"sim",
           {{"sensor",
             {{"serial", "DRIFT-1"},
              {"B0_nT", {kB0_nT[0] + i * kDriftPerCalibration_nT, kB0_nT[1], kB0_nT[2]}}}}}}};
      spit(dir_ / "c.json", config.dump());
      const auto r = bench(
          "run quick-cal.json --config c.json --db bench.db --report-dir r "
          "--yes --quiet --seed " +
          std::to_string(i + 1));
      ASSERT_EQ(r.exit_code, 0) << r.err;
    }
    // The runs took seconds; the history they stand for took months.
    sqlite3* db = nullptr;
    ASSERT_EQ(sqlite3_open((dir_ / "bench.db").c_str(), &db), SQLITE_OK);
    const std::string sql =
        "UPDATE runs SET started_at = strftime('%Y-%m-%dT%H:%M:%fZ', '2025-01-01', "
        "((id - 1) * " +
        std::to_string(kDaysApart) +
        ") || ' days'), ended_at = strftime('%Y-%m-%dT%H:%M:%fZ', '2025-01-01', ((id - 1) * " +
        std::to_string(kDaysApart) + ") || ' days', '+1 hour')";
    EXPECT_EQ(sqlite3_exec(db, sql.c_str(), nullptr, nullptr, nullptr), SQLITE_OK);
    sqlite3_close(db);
  }
};

TEST_F(Interval, AKnownDriftProposesTheTimeItTakesToUseUpTheUncertainty) {
  history(false);
  const auto r = bench("interval --serial DRIFT-1 --format json --db bench.db");
  ASSERT_EQ(r.exit_code, 0) << r.err;
  const json j = json::parse(r.out);
  EXPECT_NEAR(j["span_days"].get<double>(), (kCalibrations - 1) * kDaysApart, 1.0);
  const json& b0 = j["parameters"]["B0_x_nT"];
  EXPECT_TRUE(b0["significant"]);
  const double drift_per_day = kDriftPerCalibration_nT / kDaysApart;
  EXPECT_NEAR(b0["drift_per_day"].get<double>(), drift_per_day, 0.2 * drift_per_day);
  // The interval the known drift gives with the U the fits certify.
  const double expected = b0["U"].get<double>() / drift_per_day;
  ASSERT_TRUE(j["interval_days"].is_number()) << j.dump(2);
  EXPECT_EQ(j["limiting"], "B0_x_nT") << j.dump(2);
  EXPECT_NEAR(j["interval_days"].get<double>(), expected, 0.25 * expected) << j.dump(2);
  // The reasoning, for a person.
  const auto text = bench("interval --serial DRIFT-1 --db bench.db");
  EXPECT_NE(text.out.find("proposed interval: " + std::to_string(j["interval_days"].get<int>()) +
                          " days, set by B0_x_nT"),
            std::string::npos)
      << text.out;
  // Not configured: the certificate recommends no date.
  const json doc = json::parse(bench("report --run 6 --format json --db bench.db").out);
  EXPECT_TRUE(doc["certificate"]["recalibration_date"].is_null());
}

TEST_F(Interval, TheCertificateUsesTheProposalWhenTheStationSaysSo) {
  history(true);
  const json j = json::parse(bench("interval --serial DRIFT-1 --format json --db bench.db").out);
  ASSERT_TRUE(j["interval_days"].is_number());
  const json doc = json::parse(bench("report --run 6 --format json --db bench.db").out);
  const std::string calibrated = doc["certificate"]["calibration_date"];
  EXPECT_EQ(calibrated, "2025-10-28");  // 5 × 60 days after 2025-01-01
  const std::string due = doc["certificate"]["recalibration_date"];
  // The date `interval_days` after the calibration, by the calendar.
  const auto days = j["interval_days"].get<int>();
  const auto r = shell("date -u -d '2025-10-28 + " + std::to_string(days) + " days' +%F");
  EXPECT_EQ(due + "\n", r.out);
}

}  // namespace
}  // namespace hb::e2e
