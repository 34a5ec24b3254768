// The coil system's calibration as a stored, numbered result (recipes/coil-system.json on the
// in-process simulated cage): it recovers the hidden K and ambient field, stores its sweep and
// document, and a DUT run through it sets its fields with it, takes its uncertainty terms,
// names it on its certificate and is found by `bench trace`.
#include <sqlite3.h>

#include <algorithm>
#include <cmath>
#include <fstream>

#include "hb/app/coil_calibration.hpp"
#include "hb/common/errors.hpp"
#include "hb/report/formats.hpp"
#include "hb/report/report.hpp"
#include "hb/sim/physics.hpp"
#include "run_fixture.hpp"

namespace hb::test {
namespace {

// A cage whose coils are 1.5 % off a nominal 90 000 nT/A each way, coupled by a few hundred
// nT/A, in an Earth-like field of 48 000 nT: the truth the calibration must find.
constexpr double kTrueK[3][3] = {
    {91350.0, 420.0, -310.0}, {250.0, 88650.0, 380.0}, {-180.0, 520.0, 91300.0}};
constexpr double kTrueAmbient[3] = {18500.0, -2400.0, 44300.0};

std::string hidden_cage_truth(std::uint64_t seed, const std::string& reference_error = "") {
  std::string k = "[";
  for (int i = 0; i < 3; ++i)
    k += (i ? ", [" : "[") + std::to_string(kTrueK[i][0]) + ", " + std::to_string(kTrueK[i][1]) +
         ", " + std::to_string(kTrueK[i][2]) + "]";
  k += "]";
  return R"("sim": {"seed": )" + std::to_string(seed) + R"(, "cage": {"coil_matrix_nT_per_A": )" +
         k + R"(, "ambient_nT": [)" + std::to_string(kTrueAmbient[0]) + ", " +
         std::to_string(kTrueAmbient[1]) + ", " + std::to_string(kTrueAmbient[2]) +
         R"(]}, "reference": {"noise_nT": 0.2)" + reference_error + "}}";
}

// The cage with its reference certified; `extra` goes into the station object.
app::Configuration certified_cage(const std::string& station_extra = "", std::uint64_t seed = 1,
                                  const std::string& cage = "") {
  const std::string text =
      R"({"coil": "sim-supplies", "magnetometer": "sim", "reference_magnetometer": "sim",
          "power": "sim", )" +
      cage + hidden_cage_truth(seed) +
      R"(, "station": {"reference_magnetometer": {"certificate": "REF-2026-017", "U_nT": 2.5,
          "due": "2099-06-30"})" +
      station_extra + "}}";
  return app::configuration_from_json(common::parse_json(text, "bench.json"), "bench.json");
}

class CoilCalibrationTest : public RunFixtureTest {
 protected:
  app::CoilRunEnd calibrate(const app::Configuration& config, const std::string& report_dir = "") {
    app::CoilRun run;
    run.config = config;
    run.db_path = db_path();
    run.report_dir = report_dir;
    run.operator_name = "tester";
    return app::run_coil_system_recipe(app::load_coil_system_recipe(recipe("coil-system.json")),
                                       run, nullptr, nullptr);
  }
};

TEST_F(CoilCalibrationTest, TheRecipeRecoversTheHiddenMatrixAndAmbientField) {
  const auto end = calibrate(certified_cage(), dir_.file("reports"));
  ASSERT_EQ(end.status, common::RunStatus::completed);
  const auto& k = end.coil_system["matrix_nT_per_A"];
  const auto& a = end.coil_system["ambient_nT"];
  for (int i = 0; i < 3; ++i) {
    for (int j = 0; j < 3; ++j)
      EXPECT_LT(std::abs(k[i][j].get<double>() - kTrueK[i][j]), 50e-6 * kTrueK[j][j])
          << "K" << i << j;
    EXPECT_LT(std::abs(a[i].get<double>() - kTrueAmbient[i]), 2.0) << "ambient " << i;
  }
  // Linearity of straight coils, orthogonality of the truth's columns.
  for (int i = 0; i < 3; ++i)
    EXPECT_LT(end.coil_system["linearity"]["residual_ppm_of_full_scale"][i].get<double>(), 10.0);
  // cos θ_xy ≈ K_xy/K_yy + K_yx/K_xx for small couplings.
  const double xy_deg = (420.0 / 88650.0 + 250.0 / 91350.0) * 57.29578;
  EXPECT_NEAR(end.coil_system["orthogonality"]["non_orthogonality_deg"][2].get<double>(), xy_deg,
              1e-3);

  // Stored: the sweep, the document under its own number, and the certificate of that number.
  db::Store store = db::Store::open(db_path());
  EXPECT_EQ(store.coil_points(end.run_id).size(), 63u);
  const auto record = store.coil_calibration(end.number);
  ASSERT_TRUE(record);
  EXPECT_EQ(record->run_id, end.run_id);
  EXPECT_EQ(record->reference_certificate, "REF-2026-017");
  EXPECT_EQ(store.certificate(end.run_id)->number, end.number);
  EXPECT_NE(end.number.find("-K0"), std::string::npos) << end.number;
  ASSERT_TRUE(end.report_base);
  std::ifstream json(*end.report_base + ".json");
  const auto report = nlohmann::json::parse(json);
  const auto& cs = report["coil_system"];
  EXPECT_EQ(cs["number"], end.number);
  for (const char* key : {"matrix_nT_per_A", "ambient_nT", "linearity", "orthogonality"})
    EXPECT_TRUE(cs.contains(key)) << key;
  EXPECT_TRUE(cs["expanded_uncertainties"].contains("matrix_nT_per_A"));
  EXPECT_TRUE(cs["expanded_uncertainties"].contains("ambient_nT"));
  std::ifstream pdf(*end.report_base + ".pdf");
  std::string head(5, '\0');
  pdf.read(head.data(), 5);
  EXPECT_EQ(head, "%PDF-");
  // `bench report --run` renders the same certificate again from the store.
  const auto again = app::coil_system_report(db_path(), end.run_id, "json");
  ASSERT_TRUE(again);
  EXPECT_EQ(nlohmann::json::parse(*again)["coil_system"]["number"], end.number);
  EXPECT_THROW(app::coil_system_report(db_path(), end.run_id, "html"), common::InputError);
}

TEST_F(CoilCalibrationTest, TheBudgetNamesEveryTermAndTheReferenceDominatesTheDiagonal) {
  const auto end = calibrate(certified_cage());
  std::vector<std::string> terms;
  for (const auto& t : end.coil_system["budget"]) terms.push_back(t["term"]);
  EXPECT_EQ(terms,
            (std::vector<std::string>{"reference magnetometer (certificate)",
                                      "reference magnetometer (noise)", "current readback (gain)",
                                      "current readback (noise)", "fit (lack of fit)"}));
  // U(K_xx): the reference's 2.5 nT (k = 2) as a scale error at the sweep's largest |B_x|,
  // 18 500 + 91 350 nT, is 1.25/109 850 of K_xx, doubled.
  const double expected = 2.0 * 1.25 / (18500.0 + 91350.0) * 91350.0;
  EXPECT_NEAR(end.coil_system["expanded_uncertainties"]["matrix_nT_per_A"][0][0].get<double>(),
              expected, 0.02 * expected);
  // The ambient field's U holds the reference's offset at least.
  for (int i = 0; i < 3; ++i)
    EXPECT_GE(end.coil_system["expanded_uncertainties"]["ambient_nT"][i].get<double>(), 2.5);
}

TEST_F(CoilCalibrationTest, RefusedWithoutAReferenceCertificateOrPastItsDue) {
  app::Configuration config = certified_cage();
  config.station.reference_magnetometer.reset();
  EXPECT_THROW(calibrate(config), common::InputError);
  config = certified_cage();
  config.station.reference_magnetometer->due = "2020-01-01";
  try {
    calibrate(config);
    ADD_FAILURE() << "accepted a reference past its due date";
  } catch (const common::InputError& e) {
    EXPECT_NE(std::string(e.what()).find("was due 2020-01-01"), std::string::npos) << e.what();
  }
}

// A DUT run on the cage whose configuration still holds a nominal K (no coupling, 90 000 nT/A)
// and no ambient field: only the coil calibration the station names makes its fields right.
constexpr const char* kStaleCage = R"("cage": {"coil_matrix_nT_per_A": [[90000, 0, 0],
    [0, 90000, 0], [0, 0, 90000]], "ambient_nT": [0, 0, 0]}, )";

app::RunEnd run_dut_on_cage(db::Store& store, const app::Configuration& config,
                            const std::string& db, const std::string& recipe_path) {
  app::NewRun run;
  run.config = config;
  run.instruments.seed = 7;
  run.db_path = db;
  app::RunHooks hooks;
  hooks.assume_yes = true;
  return app::run_recipe(store, app::load_recipe(recipe_path), run, hooks);
}

// The largest |A_ij − A_ij(truth)| of a run's paper fit: the simulated sensor's default A.
double worst_A_error(db::Store& store, int64_t run_id) {
  const auto fit = store.latest_fit(run_id, "paper");
  if (!fit) return 1.0;
  const auto a = nlohmann::json::parse(fit->parameters_json)["parameters"]["A"];
  const sim::SensorTruth truth;
  double worst = 0.0;
  for (std::size_t i = 0; i < 3; ++i)
    for (std::size_t j = 0; j < 3; ++j)
      worst = std::max(worst, std::abs(a[i][j].get<double>() - truth.A[i][j]));
  return worst;
}

TEST_F(CoilCalibrationTest, ADutRunSetsItsFieldsThroughTheCoilCalibrationAndNamesIt) {
  const auto coil = calibrate(certified_cage());
  // The same sensor and seed on the VMS-12 bench: the accuracy the cage must reach.
  db::Store store = db::Store::open(db_path());
  app::NewRun vms;
  vms.instruments.seed = 7;
  vms.db_path = db_path();
  app::RunHooks hooks;
  hooks.assume_yes = true;
  const auto on_vms =
      app::run_recipe(store, app::load_recipe(recipe("hmr2300-paper.json")), vms, hooks);
  ASSERT_EQ(on_vms.status, common::RunStatus::completed);

  const auto config =
      certified_cage(R"(, "coil_calibration": ")" + coil.number + R"(")", 1, kStaleCage);
  const auto dut = run_dut_on_cage(store, config, db_path(), recipe("hmr2300-paper.json"));
  ASSERT_EQ(dut.status, common::RunStatus::completed) << dut.reason;
  EXPECT_EQ(dut.verdict, app::Verdict::passed);
  // A validation on the same coils cannot see their scale (the sensor's A absorbs it): the
  // sensor's fitted A against its simulated truth can. The same sensor and seed on the VMS-12
  // bench, whose coils are exact, make the floor.
  const double cage_error = worst_A_error(store, dut.run_id);
  const double vms_error = worst_A_error(store, on_vms.run_id);
  RecordProperty("cage_worst_A_error", std::to_string(cage_error));
  RecordProperty("vms_worst_A_error", std::to_string(vms_error));
  EXPECT_LT(cage_error, 1.3 * vms_error);

  // Its budget took the coil calibration's terms, not the typed ones.
  const auto inputs = store.analysis_inputs(dut.run_id);
  ASSERT_TRUE(inputs);
  EXPECT_DOUBLE_EQ(inputs->coil_constant_rel,
                   coil.coil_system["dut_terms"]["coil_constant_rel"].get<double>());
  EXPECT_DOUBLE_EQ(inputs->orthogonality_deg,
                   coil.coil_system["dut_terms"]["orthogonality_deg"].get<double>());

  // Its certificate names the coil calibration and the reference's certificate.
  ASSERT_TRUE(dut.certificate);
  const auto report = report::build_report(store, dut.run_id, "");
  const std::string json = report::render_json(report).dump();
  EXPECT_NE(json.find("\"coil_calibration\":\"" + coil.number + "\""), std::string::npos);
  EXPECT_NE(json.find("\"reference_magnetometer_certificate\":\"REF-2026-017\""),
            std::string::npos);
  for (const auto& format : report::formats())
    if (format.name == "md") {
      EXPECT_NE(format.render(report).find(coil.number), std::string::npos);
    }

  // And the trace from either standard finds it; the VMS-12 run rests on neither.
  const auto by_coil = app::trace_certificates(db_path(), coil.number);
  ASSERT_EQ(by_coil.size(), 1u);
  EXPECT_EQ(by_coil[0].number, *dut.certificate);
  std::vector<std::string> by_reference;
  for (const auto& t : app::trace_certificates(db_path(), "REF-2026-017"))
    by_reference.push_back(t.number);
  EXPECT_EQ(by_reference.size(), 2u);
  EXPECT_NE(std::find(by_reference.begin(), by_reference.end(), coil.number), by_reference.end());
  EXPECT_NE(std::find(by_reference.begin(), by_reference.end(), *dut.certificate),
            by_reference.end());
}

TEST_F(CoilCalibrationTest, TheStaleCageWithoutTheCoilCalibrationMissesTheFields) {
  // The same DUT run as above without station.coil_calibration: the control, which shows the
  // test above depends on the calibration being applied.
  db::Store store = db::Store::open(db_path());
  const auto dut = run_dut_on_cage(store, certified_cage("", 1, kStaleCage), db_path(),
                                   recipe("hmr2300-paper.json"));
  ASSERT_EQ(dut.status, common::RunStatus::completed) << dut.reason;
  // A stale K 1.5 % off shows in the sensor's A as 1.5 % (the VMS-12's floor is ~1e-4).
  EXPECT_GT(worst_A_error(store, dut.run_id), 0.01);
}

TEST_F(CoilCalibrationTest, ADutRunRefusesACoilCalibrationPastDueOfAnotherStationOrUnknown) {
  const auto coil = calibrate(certified_cage());
  db::Store store = db::Store::open(db_path());
  const auto refusal = [&](const app::Configuration& config) -> std::string {
    try {
      run_dut_on_cage(store, config, db_path(), recipe("hmr2300-paper.json"));
    } catch (const common::InputError& e) {
      return e.what();
    }
    return "accepted";
  };
  const std::string named = R"(, "coil_calibration": ")" + coil.number + R"(")";
  EXPECT_NE(
      refusal(certified_cage(R"(, "coil_calibration": "NO-SUCH-K1")")).find("no coil calibration"),
      std::string::npos);
  {
    // Past due: the stored record's due date moved into the past.
    sqlite3* raw = nullptr;
    ASSERT_EQ(sqlite3_open(db_path().c_str(), &raw), SQLITE_OK);
    ASSERT_EQ(sqlite3_exec(raw, "UPDATE coil_calibrations SET due = '2020-01-01'", nullptr, nullptr,
                           nullptr),
              SQLITE_OK);
    sqlite3_close(raw);
  }
  EXPECT_NE(refusal(certified_cage(named)).find("was due 2020-01-01"), std::string::npos);
  // Last: a configured station id is kept in the database from then on.
  EXPECT_NE(refusal(certified_cage(named + R"(, "id": "cage-9")")).find("was made on station"),
            std::string::npos);
  // Nothing was stored for the refused runs: only the coil calibration's run.
  EXPECT_EQ(store.runs().size(), 1u);
}

TEST_F(CoilCalibrationTest, TheSimulatedAmbientFieldDriftsAsConfigured) {
  // A 30 nT swing over a day: at a quarter period the field is half the swing above its mean,
  // at three quarters half below; the reference and the DUT both see it.
  const auto config = app::configuration_from_json(
      common::parse_json(R"({"coil": "sim-supplies", "magnetometer": "sim",
          "reference_magnetometer": "sim", "sim": {"cage": {"ambient_nT": [18500, -2400, 44300],
          "ambient_drift": {"swing_nT": [30, 0, 10], "period_s": 86400}},
          "reference": {"noise_nT": 0}}})",
                         "drift.json"),
      "drift.json");
  auto b = app::make_instruments(config);
  b.coil->set_output(false);
  b.clock->sleep_for(86400.0 / 4);
  const auto high = b.reference->read_field_nT();
  b.clock->sleep_for(86400.0 / 2);
  const auto low = b.reference->read_field_nT();
  EXPECT_NEAR(high[0] - low[0], 30.0, 1e-6);
  EXPECT_NEAR(high[1] - low[1], 0.0, 1e-6);
  EXPECT_NEAR(high[2] - low[2], 10.0, 1e-6);
  EXPECT_NEAR(0.5 * (high[0] + low[0]), 18500.0, 1e-6);
}

}  // namespace
}  // namespace hb::test
