// The in-process supply cage ("coil": "sim-supplies"): the simulated DUT and the reference see
// the field the cage makes, K·I + B_ambient, through the calibration the controller was given;
// and what the configuration refuses about a cage.
#include "hb/app/coil_system.hpp"
#include "hb/app/configuration.hpp"
#include "hb/app/instrument_factory.hpp"
#include "hb/common/errors.hpp"
#include "hb/sim/sim_config.hpp"
#include "run_fixture.hpp"

namespace hb::test {
namespace {

// A DUT that reports the field as it is (unit gain, no offset, no noise), so what it reads is
// the cage's field.
const char* kIdealSensor = R"("sensor": {"B0_nT": [0, 0, 0], "b_nT": [0, 0, 0],
    "A": [[1, 0, 0], [0, 1, 0], [0, 0, 1]], "noise_nT": 0, "session_sigma_nT": 0,
    "quantize": false})";

app::Configuration cage_config(const std::string& cage) {
  const std::string text = std::string(R"({"coil": "sim-supplies", "magnetometer": "sim",
      "reference_magnetometer": "sim", "power": "none", )") +
                           cage + R"("sim": {)" + kIdealSensor +
                           R"(, "reference": {"noise_nT": 0},
      "cage": {"ambient_nT": [20000, -3000, 45000], "current_noise_A": 0}}})";
  return app::configuration_from_json(common::parse_json(text, "bench.json"), "bench.json");
}

// Sets `field`, waits 20 τ, and returns what the DUT and the reference read.
std::pair<instruments::Vec3, instruments::Vec3> apply(app::InstrumentSet& b,
                                                      const instruments::Vec3& field) {
  b.coil->set_field({0.0, 0.0, 0.0});
  b.coil->set_output(true);
  b.coil->set_field(field);
  b.clock->sleep_for(1.0);
  instruments::MagnetometerSettings settings;
  b.magnetometer->configure(settings);
  b.magnetometer->start_stream();
  const auto samples = b.magnetometer->read(4, 2.0);  // past the 3 invalid after power-up
  return {samples.back().field_nT, b.reference->read_field_nT()};
}

TEST(SupplyCageBench, TheDutSeesTheFieldTheCageMakes) {
  auto config = cage_config("");
  auto b = app::make_instruments(config);
  ASSERT_TRUE(b.reference);
  const instruments::Vec3 target{3000.0, -7000.0, 12000.0};
  const auto [dut, ref] = apply(b, target);
  for (std::size_t i = 0; i < 3; ++i) {
    EXPECT_NEAR(dut[i], target[i], 1e-3) << i;
    EXPECT_NEAR(ref[i], target[i], 1e-3) << i;
  }
}

TEST(SupplyCageBench, TheControllerUsesTheCalibrationItWasGiven) {
  // The controller believes the ambient field is 100 nT larger in x than it is: the cage then
  // makes 100 nT less than asked in x, and its readback, computed with the same belief, does
  // not see it. Only the DUT and the reference do.
  auto config = cage_config(R"("cage": {"coil_matrix_nT_per_A": [[90000.0, 420.0, -310.0],
      [250.0, 88500.0, 380.0], [-180.0, 520.0, 91200.0]], "ambient_nT": [20100, -3000, 45000]},)");
  auto b = app::make_instruments(config);
  const instruments::Vec3 target{1000.0, 2000.0, -3000.0};
  const auto [dut, ref] = apply(b, target);
  EXPECT_NEAR(dut[0], target[0] - 100.0, 1e-3);
  EXPECT_NEAR(ref[0], target[0] - 100.0, 1e-3);
  EXPECT_NEAR(dut[1], target[1], 1e-3);
  EXPECT_NEAR(b.coil->read_field()[0], target[0], 1e-3);
}

std::string cage_refusal(const std::string& text) {
  try {
    app::configuration_from_json(common::parse_json(text, "bench.json"), "bench.json");
  } catch (const InputError& e) {
    return e.what();
  }
  return "accepted";
}

TEST(SupplyCageBench, ConfigurationRefusals) {
  // Accepted without a calibration (calibrate-coils measures it), refused when made, before
  // anything is connected.
  const auto uncalibrated = app::configuration_from_json(
      common::parse_json(R"({"coil": "scpi-supplies://127.0.0.1:1,127.0.0.1:2,127.0.0.1:3",
                             "magnetometer": "hmr2300:///dev/null", "power": "none"})",
                         "bench.json"),
      "bench.json");
  try {
    app::make_instruments(uncalibrated);
    ADD_FAILURE() << "made a supply cage without its calibration";
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("a supply cage needs its calibration"), std::string::npos)
        << e.what();
  }
  EXPECT_NE(cage_refusal(R"({"coil": "scpi-supplies://a:1,b:2", "magnetometer": "hmr2300:///dev/x",
                        "power": "none"})")
                .find("bench.json: coil: supplies URI"),
            std::string::npos);
  EXPECT_NE(
      cage_refusal(R"({"coil": "scpi-supplies://a:1,b:2,c:3", "magnetometer": "hmr2300:///dev/x",
                        "cage": {"coil_matrix_nT_per_A": [[1,0,0],[0,1,0],[0,0,1]],
                                 "ambient_nT": [0,0,0]}})")
          .find("a supply cage has no DUT relay"),
      std::string::npos);
  EXPECT_NE(cage_refusal(R"({"coil": "sim-supplies", "cage": {"ambient_nT": [0, 0, 0]}})")
                .find("give both coil_matrix_nT_per_A and ambient_nT"),
            std::string::npos);
  EXPECT_NE(cage_refusal(R"({"coil": "sim-supplies", "cage": {"coil_matrix_nT_per_A":
                        [[1,2,3],[2,4,6],[0,0,1]], "ambient_nT": [0, 0, 0]}})")
                .find("singular"),
            std::string::npos);
  EXPECT_NE(cage_refusal(R"({"coil": "sim-supplies", "magnetometer": "hmr2300:///dev/x"})")
                .find("the magnetometer must be 'sim'"),
            std::string::npos);
  EXPECT_NE(
      cage_refusal(R"({"reference_magnetometer": "scpi://h:0"})").find("reference_magnetometer"),
      std::string::npos);
  EXPECT_EQ(
      cage_refusal(R"({"coil": "scpi-supplies://a:1,b:2,c:3", "magnetometer": "hmr2300:///dev/x",
                        "power": "none", "reference_magnetometer": "scpi://h:5025",
                        "cage": {"coil_matrix_nT_per_A": [[1,0,0],[0,1,0],[0,0,1]],
                                 "ambient_nT": [0,0,0], "ramp_A_per_s": 0.5}})"),
      "accepted");
}

class SupplyCageRun : public RunFixtureTest {};

TEST_F(SupplyCageRun, QuickRecipeCompletesOnTheSimulatedCage) {
  // The default simulated DUT (the paper's sensor) in the default simulated cage, whose hidden
  // K and ambient field the controller is given: the whole procedure, fitted and validated.
  auto store = open_store(db_path());
  NewRun run;
  run.config = configuration_from_json(
      parse_json(
          R"({"coil": "sim-supplies", "magnetometer": "sim", "reference_magnetometer": "sim"})",
          "bench.json"),
      "bench.json");
  run.db_path = db_path();
  RunHooks hooks;
  hooks.assume_yes = true;
  const RunEnd end = run_recipe(store, load_recipe(recipe("quick.json")), run, hooks);
  EXPECT_EQ(end.status, RunStatus::completed) << end.reason;
  EXPECT_EQ(end.verdict, Verdict::passed) << end.reason;
}

TEST(SupplyCageBench, TheStationHoldsTheReferenceMagnetometersCertificate) {
  const auto config =
      app::configuration_from_json(common::parse_json(R"({"station": {"reference_magnetometer":
          {"certificate": "REF-2026-017", "U_nT": 2.5, "due": "2027-06-30"}}})",
                                                      "bench.json"),
                                   "bench.json");
  ASSERT_TRUE(config.station.reference_magnetometer);
  EXPECT_EQ(config.station.reference_magnetometer->certificate, "REF-2026-017");
  EXPECT_DOUBLE_EQ(config.station.reference_magnetometer->U_nT, 2.5);
  const auto back =
      app::configuration_from_json(config.to_json(), "stored").station.reference_magnetometer;
  EXPECT_EQ(back, config.station.reference_magnetometer);
  EXPECT_NE(cage_refusal(R"({"station": {"reference_magnetometer": {"certificate": "X",
                            "U_nT": -1, "due": "2027-06-30"}}})")
                .find("reference_magnetometer.U_nT"),
            std::string::npos);
}

class CoilSystemCalibration : public RunFixtureTest {};

TEST_F(CoilSystemCalibration, RecoversTheSimulatedCagesHiddenTruth) {
  // A truth unlike the defaults, and a configured calibration that is wrong: the sweep uses
  // neither, only currents and the reference.
  const auto config = configuration_from_json(parse_json(R"({"coil": "sim-supplies",
      "magnetometer": "sim", "reference_magnetometer": "sim",
      "cage": {"coil_matrix_nT_per_A": [[1, 0, 0], [0, 1, 0], [0, 0, 1]], "ambient_nT": [0, 0, 0]},
      "sim": {"cage": {"coil_matrix_nT_per_A": [[70000, -900, 300], [600, 72000, -450],
                                                [-200, 350, 69000]],
                       "ambient_nT": [-12000, 5000, 38000]},
              "reference": {"noise_nT": 1.0}}})",
                                                         "bench.json"),
                                              "bench.json");
  const auto truth = sim::sim_config_from_json(config.sim, "bench.json");
  const auto r = calibrate_coil_system(config, db_path(), {});
  ASSERT_EQ(r["points"], 63);
  for (std::size_t i = 0; i < 3; ++i) {
    for (std::size_t j = 0; j < 3; ++j) {
      const double sigma = r["sigma"]["coil_matrix_nT_per_A"][i][j];
      EXPECT_NEAR(r["cage"]["coil_matrix_nT_per_A"][i][j].get<double>(),
                  truth.cage.coil_matrix_nT_per_A[i][j], 5 * sigma)
          << i << j;
    }
    EXPECT_NEAR(r["cage"]["ambient_nT"][i].get<double>(), truth.cage.ambient_nT[i],
                5 * r["sigma"]["ambient_nT"][i].get<double>());
  }
  // What it found, given back as the cage's calibration, makes the fields asked for.
  auto calibrated = config;
  calibrated.cage = r["cage"];
  auto b = make_instruments(calibrated);
  const instruments::Vec3 target{4000.0, -6000.0, 9000.0};
  b.coil->set_field({0.0, 0.0, 0.0});
  b.coil->set_output(true);
  b.coil->set_field(target);
  b.clock->sleep_for(1.0);
  double mean[3] = {0, 0, 0};
  for (int k = 0; k < 100; ++k) {
    const auto f = b.reference->read_field_nT();
    for (std::size_t i = 0; i < 3; ++i) mean[i] += f[i] / 100.0;
  }
  for (std::size_t i = 0; i < 3; ++i) EXPECT_NEAR(mean[i], target[i], 1.0) << i;
}

TEST_F(CoilSystemCalibration, NeedsASupplyCageAndAReference) {
  const auto no_reference = configuration_from_json(
      parse_json(R"({"coil": "sim-supplies", "magnetometer": "sim"})", "bench.json"), "bench.json");
  EXPECT_THROW(calibrate_coil_system(no_reference, db_path(), {}), InputError);
  const auto modbus =
      configuration_from_json(parse_json(R"({"coil": "sim"})", "bench.json"), "bench.json");
  EXPECT_THROW(calibrate_coil_system(modbus, db_path(), {}), InputError);
  CoilSweepOptions few;
  few.levels = 20;
  const auto cage = configuration_from_json(
      parse_json(R"({"coil": "sim-supplies", "reference_magnetometer": "sim"})", "bench.json"),
      "bench.json");
  EXPECT_THROW(calibrate_coil_system(cage, db_path(), few), InputError);
}

}  // namespace
}  // namespace hb::test
