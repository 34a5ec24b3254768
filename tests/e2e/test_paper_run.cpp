// End to end: the paper's procedure on the default simulated bench, and on a sensor given in
// --config, through the real `bench` program, its SQLite file and its reports.
#include <sqlite3.h>

#include <nlohmann/json.hpp>

#include "e2e_support.hpp"
#include "hb/calib/design.hpp"
#include "hb/calib/paper_data.hpp"

namespace hb::e2e {
namespace {

using calib::Mat3;
using calib::Vec3;
using nlohmann::json;

long long query_int(const std::filesystem::path& db, const std::string& sql) {
  sqlite3* h = nullptr;
  EXPECT_EQ(sqlite3_open_v2(db.c_str(), &h, SQLITE_OPEN_READONLY, nullptr), SQLITE_OK);
  sqlite3_stmt* st = nullptr;
  EXPECT_EQ(sqlite3_prepare_v2(h, sql.c_str(), -1, &st, nullptr), SQLITE_OK) << sql;
  long long v = -1;
  if (sqlite3_step(st) == SQLITE_ROW) v = sqlite3_column_int64(st, 0);
  sqlite3_finalize(st);
  sqlite3_close(h);
  return v;
}

std::string query_text(const std::filesystem::path& db, const std::string& sql) {
  sqlite3* h = nullptr;
  EXPECT_EQ(sqlite3_open_v2(db.c_str(), &h, SQLITE_OPEN_READONLY, nullptr), SQLITE_OK);
  sqlite3_stmt* st = nullptr;
  EXPECT_EQ(sqlite3_prepare_v2(h, sql.c_str(), -1, &st, nullptr), SQLITE_OK) << sql;
  std::string v;
  if (sqlite3_step(st) == SQLITE_ROW && sqlite3_column_text(st, 0))
    v = reinterpret_cast<const char*>(sqlite3_column_text(st, 0));
  sqlite3_finalize(st);
  sqlite3_close(h);
  return v;
}

Vec3 vec(const json& j) { return {j[0].get<double>(), j[1].get<double>(), j[2].get<double>()}; }
Mat3 mat(const json& j) {
  Mat3 m;
  for (int i = 0; i < 3; ++i) m.row(i) = vec(j[static_cast<std::size_t>(i)]).transpose();
  return m;
}

struct Truth {
  Vec3 B0;
  Mat3 b_ij;
  Mat3 A;
};

// σ of every parameter the paper recipe should give on the simulated bench, from the design
// (calib/design.hpp): levels 500…5000, N = 100, 10 sessions of 1200 samples, session σ 3 nT;
// per-sample σ from 5 nT white noise, 6.667 nT counts and 0.5 nT coil noise through A.
calib::PredictedSigmas paper_sigmas(const Mat3& A, double noise_nT, double session_nT) {
  calib::PaperDesign d;
  d.levels_nT = calib::paper_sweep_levels_nT();
  d.samples_per_step = 100;
  d.sample_sigma_nT =
      calib::effective_sample_sigma_nT(noise_nT, 100000.0 / 15000.0, 0.5, A).maxCoeff();
  d.sessions = 10;
  d.samples_per_session = 1200;
  d.session_sigma_nT = session_nT;
  return calib::predict_paper_sigmas(d);
}

// k = 4: with 24 parameters checked per run the chance that an honest fit trips any bound is
// 24 × 6.3e-5 ≈ 0.15 %; the simulation is seeded, so a given seed passes or fails for good.
constexpr double kSigmas = 4.0;

void expect_recovered(const json& parameters, const Truth& t, const calib::PredictedSigmas& s) {
  const Vec3 B0 = vec(parameters.at("B0_nT"));
  const Mat3 b_ij = mat(parameters.at("b_ij_nT"));
  const Vec3 b = vec(parameters.at("b_nT"));
  const Mat3 A = mat(parameters.at("A"));
  const Vec3 b_truth = t.b_ij.rowwise().sum();
  for (int i = 0; i < 3; ++i) {
    EXPECT_NEAR(B0[i], t.B0[i], kSigmas * s.B0_nT[i]) << "B0 axis " << i;
    EXPECT_NEAR(b[i], b_truth[i], kSigmas * s.b_nT[i]) << "b axis " << i;
    for (int j = 0; j < 3; ++j) {
      EXPECT_NEAR(b_ij(i, j), t.b_ij(i, j), kSigmas * s.b_ij_nT(i, j)) << "b_" << i << j;
      EXPECT_NEAR(A(i, j), t.A(i, j), kSigmas * s.A(i, j)) << "A_" << i << j;
    }
  }
}

class PaperRun : public BenchTest {};

TEST_F(PaperRun, DefaultSimulatedBenchRecoversThePapersSensorAndPasses) {
  const auto r =
      bench("run " + quote(repo("recipes/hmr2300-paper.json")) + " --db bench.db --quiet");
  ASSERT_EQ(r.exit_code, 0) << r.out << r.err;
  EXPECT_NE(r.out.find("PASS"), std::string::npos) << r.out;

  const auto db = dir_ / "bench.db";
  EXPECT_EQ(query_text(db, "SELECT status FROM runs WHERE id = 1"), "completed");
  EXPECT_EQ(query_text(db, "SELECT dut_serial FROM runs WHERE id = 1"), "SIM-0001");
  // 10 sessions × 1200 + 30 sweep dwells × 100 + 14 validation dwells × 100.
  EXPECT_EQ(query_int(db, "SELECT count(*) FROM samples WHERE valid = 1"), 16400);
  EXPECT_EQ(query_int(db, "SELECT count(*) FROM steps WHERE status <> 'completed'"), 0);
  EXPECT_EQ(query_int(db, "SELECT count(*) FROM fits WHERE run_id = 1"), 3);  // paper, no-b, affine

  const auto doc = json::parse(slurp(report_of("reports", 1, ".json")));
  EXPECT_EQ(doc.at("format"), "helmholtz-bench/calibration@1");
  EXPECT_EQ(doc.at("serial"), "SIM-0001");
  EXPECT_EQ(doc.at("model"), "paper");
  EXPECT_TRUE(doc.at("validation").at("passed").get<bool>());
  EXPECT_EQ(doc.at("validation").at("vectors").size(), 14u);
  EXPECT_EQ(doc.at("zero_field").at("session_means_nT").size(), 10u);

  const Mat3 A = calib::paper_A();
  Truth t{calib::paper_B0_nT(), Mat3::Zero(), A};
  for (int j = 0; j < 3; ++j) t.b_ij.col(j) = calib::paper_b_nT() / 3.0;  // docs/simulation.md
  expect_recovered(doc.at("parameters"), t, paper_sigmas(A, 5.0, 3.0));

  // The report for the serial is the stored calibration of its latest completed run.
  const auto rep = bench("report --serial SIM-0001 --format json --db bench.db");
  ASSERT_EQ(rep.exit_code, 0) << rep.err;
  EXPECT_EQ(json::parse(rep.out).at("parameters"), doc.at("parameters"));
  EXPECT_TRUE(std::filesystem::exists(report_of("reports", 1, ".md")));
}

TEST_F(PaperRun, SensorFromConfigIsRecoveredAndReportedUnderItsSerial) {
  Truth t;
  t.B0 = Vec3(250.0, -880.0, 1500.0);
  t.b_ij << 4.0, -6.0, 2.5, -12.0, 8.0, 3.0, 1.5, -2.0, -9.0;
  t.A << 1.021, 0.013, -0.030, -0.008, 0.987, 0.021, 0.017, -0.044, 1.004;
  json sensor = {{"serial", "DUT-4711"},     {"B0_nT", {t.B0[0], t.B0[1], t.B0[2]}},
                 {"b_ij_nT", json::array()}, {"A", json::array()},
                 {"noise_nT", 3.0},          {"session_sigma_nT", 2.0}};
  for (int i = 0; i < 3; ++i) {
    sensor["b_ij_nT"].push_back({t.b_ij(i, 0), t.b_ij(i, 1), t.b_ij(i, 2)});
    sensor["A"].push_back({t.A(i, 0), t.A(i, 1), t.A(i, 2)});
  }
  spit(dir_ / "bench.json",
       json{{"coil", "sim"}, {"magnetometer", "sim"}, {"sim", {{"seed", 7}, {"sensor", sensor}}}}
           .dump());

  const auto r = bench("run " + quote(repo("recipes/hmr2300-paper.json")) +
                       " --config bench.json --db bench.db --quiet");
  ASSERT_EQ(r.exit_code, 0) << r.out << r.err;
  const auto doc = json::parse(slurp(report_of("reports", 1, ".json")));
  EXPECT_EQ(doc.at("serial"), "DUT-4711");
  expect_recovered(doc.at("parameters"), t, paper_sigmas(t.A, 3.0, 2.0));

  const auto runs = bench("runs --serial DUT-4711 --db bench.db");
  ASSERT_EQ(runs.exit_code, 0) << runs.err;
  EXPECT_NE(runs.out.find("DUT-4711"), std::string::npos) << runs.out;
  // A completed run's result is its verdict.
  EXPECT_NE(runs.out.find(" PASS "), std::string::npos) << runs.out;
}

TEST_F(PaperRun, ASaturatedSensorIsNamedWithItsOwnExitStatusNotAsAFailedValidation) {
  // An offset 5 nT short of the HMR2300's ±200 000 nT: every zero-field dwell clips.
  spit(dir_ / "bench.json",
       json{{"coil", "sim"},
            {"magnetometer", "sim"},
            {"sim", {{"seed", 3}, {"sensor", {{"B0_nT", {199995.0, 0.0, 0.0}}}}}}}
           .dump());
  const auto check = bench("check " + quote(repo("recipes/quick.json")) + " --config bench.json");
  ASSERT_EQ(check.exit_code, 0) << check.err;
  EXPECT_NE(check.err.find("full scale"), std::string::npos) << check.err;
  const auto r = bench("run " + quote(repo("recipes/quick.json")) +
                       " --config bench.json --db bench.db --quiet");
  EXPECT_EQ(r.exit_code, 4) << r.out << r.err;
  EXPECT_NE(r.err.find("the sensor saturated"), std::string::npos) << r.err;
  EXPECT_NE(r.err.find("full scale of ±200000 nT"), std::string::npos) << r.err;
  // The run is kept, completed, and its log says why it is not a calibration.
  EXPECT_EQ(query_text(dir_ / "bench.db", "SELECT status FROM runs WHERE id = 1"), "completed");
  EXPECT_GE(query_int(dir_ / "bench.db",
                      "SELECT count(*) FROM events WHERE message LIKE '%the sensor saturated%'"),
            1);
}

TEST_F(PaperRun, SameSeedGivesTheSameCalibrationAndAnotherSeedAnother) {
  const std::string recipe = quote(repo("recipes/hmr2300-paper.json"));
  ASSERT_EQ(bench("run " + recipe + " --db a.db --seed 11 --quiet --report-dir ra").exit_code, 0);
  ASSERT_EQ(bench("run " + recipe + " --db b.db --seed 11 --quiet --report-dir rb").exit_code, 0);
  ASSERT_EQ(bench("run " + recipe + " --db c.db --seed 12 --quiet --report-dir rc").exit_code, 0);
  const auto a = json::parse(slurp(report_of("ra", 1, ".json"))).at("parameters");
  const auto b = json::parse(slurp(report_of("rb", 1, ".json"))).at("parameters");
  const auto c = json::parse(slurp(report_of("rc", 1, ".json"))).at("parameters");
  EXPECT_EQ(a, b);
  EXPECT_NE(a, c);
}

TEST_F(PaperRun, ReanalysisAddsAFitAndKeepsTheFirst) {
  ASSERT_EQ(bench("run " + quote(repo("recipes/quick.json")) + " --db bench.db --quiet").exit_code,
            0);
  const auto before = query_int(dir_ / "bench.db", "SELECT count(*) FROM fits");
  const auto first = query_text(dir_ / "bench.db", "SELECT parameters_json FROM fits WHERE id = 1");
  const auto r = bench("fit 1 --model paper --db bench.db");
  ASSERT_EQ(r.exit_code, 0) << r.err;
  EXPECT_EQ(query_int(dir_ / "bench.db", "SELECT count(*) FROM fits"), before + 1);
  EXPECT_EQ(query_text(dir_ / "bench.db", "SELECT parameters_json FROM fits WHERE id = 1"), first);
  // It ends as a run does, on the verdict of the fit just made, the one the store now holds.
  const std::string decision =
      query_text(dir_ / "bench.db",
                 "SELECT upper(replace(decision, '_', ' ')) FROM validations ORDER BY id "
                 "DESC LIMIT 1");
  const auto last_newline = r.out.find_last_of('\n', r.out.size() - 2);
  EXPECT_EQ(r.out.substr(last_newline + 1), "RESULT: " + decision + "  model paper  run 1\n")
      << r.out;
  const auto show = bench("show 1 --db bench.db");
  ASSERT_EQ(show.exit_code, 0) << show.err;
  EXPECT_NE(show.out.find("completed"), std::string::npos);
}

TEST_F(PaperRun, EachVectorIsJudgedAgainstItsOwnLimitAndAFailureExitsOne) {
  // The quick recipe's two vectors at 50 nT, plus one more at 0.1 nT: with 5 nT noise over
  // 20 samples (σ ≈ 1.2 nT per corrected axis, before the fit's own error) no vector stays
  // within 0.1 nT on all three axes ((0.066)³ ≈ 3e-4), while the 50 nT ones pass by far.
  auto recipe = json::parse(slurp(repo("recipes/quick.json")));
  recipe["steps"].push_back(
      {{"validate",
        {{"vectors_nT", {{2000, 2000, 2000}}}, {"samples", 20}, {"limit_per_axis_nT", 0.1}}}});
  spit(dir_ / "strict.json", recipe.dump(2));
  const auto r = bench("run strict.json --db bench.db --quiet");
  EXPECT_EQ(r.exit_code, 1) << r.out << r.err;
  EXPECT_NE(r.out.find("FAIL"), std::string::npos);
  EXPECT_EQ(query_text(dir_ / "bench.db", "SELECT status FROM runs WHERE id = 1"), "completed");
  const auto v = json::parse(slurp(report_of("reports", 1, ".json"))).at("validation");
  ASSERT_EQ(v.at("vectors").size(), 3u);
  EXPECT_TRUE(v["vectors"][0].at("passed").get<bool>());
  EXPECT_TRUE(v["vectors"][1].at("passed").get<bool>());
  EXPECT_FALSE(v["vectors"][2].at("passed").get<bool>());
  EXPECT_EQ(v["vectors"][2].at("limit_per_axis_nT").get<double>(), 0.1);
  EXPECT_FALSE(v.at("passed").get<bool>());
}

TEST_F(PaperRun, ARecipeThatPowerCyclesIsRefusedWithoutAPowerSwitch) {
  // The zero-field sessions power-cycle the sensor: with --power none that is bad input,
  // refused before any run is stored or any instrument moves.
  const auto r = bench("run " + quote(repo("recipes/hmr2300-paper.json")) +
                       " --power none --db bench.db --quiet");
  EXPECT_EQ(r.exit_code, 2) << r.out << r.err;
  EXPECT_NE(r.err.find("power"), std::string::npos) << r.err;
  EXPECT_FALSE(std::filesystem::exists(dir_ / "bench.db"));
}

TEST_F(PaperRun, StringsFromTheRunAreEscapedInTheReport) {
  const auto r = bench(
      "run " + quote(repo("recipes/quick.json")) +
      " --db bench.db --quiet --serial '<script>alert(1)</script>' --operator 'Eve <b>&</b>'");
  ASSERT_EQ(r.exit_code, 0) << r.out << r.err;
  const auto md = bench("report --run 1 --format md --db bench.db");
  ASSERT_EQ(md.exit_code, 0) << md.err;
  EXPECT_EQ(md.out.find("<script>"), std::string::npos) << md.out;
  EXPECT_NE(md.out.find("&lt;script&gt;"), std::string::npos) << md.out;
  EXPECT_EQ(md.out.find("<b>"), std::string::npos);
  const auto html = bench("report --run 1 --format html --db bench.db");
  ASSERT_EQ(html.exit_code, 0) << html.err;
  EXPECT_EQ(html.out.find("<script>"), std::string::npos);
  EXPECT_NE(html.out.find("&lt;script&gt;alert(1)&lt;/script&gt;"), std::string::npos);
  EXPECT_NE(html.out.find("data:image/svg+xml;base64,"),
            std::string::npos);  // the plots are inline
  // The stored serial itself is unchanged (bound parameters, no escaping in the data).
  EXPECT_EQ(query_text(dir_ / "bench.db", "SELECT dut_serial FROM runs WHERE id = 1"),
            "<script>alert(1)</script>");
}

}  // namespace
}  // namespace hb::e2e
