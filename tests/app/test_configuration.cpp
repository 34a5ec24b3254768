// The bench configuration and the instrument factory: what is refused, and where it says so.
#include <cmath>

#include "hb/analysis/analyse.hpp"
#include "hb/app/configuration.hpp"
#include "hb/app/instrument_factory.hpp"
#include "hb/common/errors.hpp"
#include "run_fixture.hpp"

namespace hb::test {
namespace {

std::string refusal(const std::string& text) {
  try {
    configuration_from_json(common::parse_json(text, "bench.json"), "bench.json");
  } catch (const InputError& e) {
    return e.what();
  } catch (const common::JsonError& e) {
    return e.what();
  }
  return "accepted";
}

TEST(Configuration, RefusalsNameTheFileAndTheKey) {
  EXPECT_EQ(refusal(R"({"coil": "sim", "coils": "sim"})"),
            "bench.json: (document): unknown key 'coils' (did you mean coil?)");
  EXPECT_EQ(refusal(R"({"power": "maybe"})"),
            "bench.json: power: must be 'sim', 'coil-relay' or 'none', not 'maybe'");
  EXPECT_EQ(refusal(R"({"coil": "sim", "coil": "sim"})"),
            "bench.json: (document): duplicate key 'coil'");
  EXPECT_EQ(refusal(R"({"sim": {"seed": "x"}})"),
            "bench.json: sim.seed: must be an integer, not a string");
  EXPECT_NE(refusal(R"({"coil": "modbus-tcp://h:0", "magnetometer": "hmr2300:///dev/x"})")
                .find("bench.json: coil: modbus URI 'modbus-tcp://h:0': port 0 outside 1..65535"),
            std::string::npos);
  EXPECT_NE(
      refusal(R"({"coil": "modbus-tcp://h", "magnetometer": "sim"})").find("cannot share a field"),
      std::string::npos);
  EXPECT_NE(refusal(R"({"coil": "modbus-tcp://h", "magnetometer": "hmr2300:///dev/x"})")
                .find("power: 'sim' is the in-process simulated relay"),
            std::string::npos);
  EXPECT_EQ(refusal(R"({"coil": "modbus-tcp://h", "magnetometer": "hmr2300:///dev/x",
                        "power": "coil-relay"})"),
            "accepted");
}

TEST(Configuration, TheStationIsReadWholeAndRefusedByKey) {
  const auto c = configuration_from_json(common::parse_json(R"({"station": {
      "id": "cage-2", "name": "Cage 2",
      "lab": {"name": "Magnetics Lab", "address": "1 Field Rd", "accreditation_id": "D-K-12345"},
      "reference": {"description": "VMS-12 coil system", "certificate": "RC-2026-017",
                    "calibrated": "2026-03-01", "due": "2027-03-01"},
      "uncertainty": {"coil_constant_rel": 5e-4, "orthogonality_deg": 0.02,
                      "residual_field_nT": 1.0, "reference_magnetometer_nT": 0.5,
                      "sensor_repeatability_nT": 3.0},
      "recalibration_interval_days": 730,
      "sync_to": "postgresql://lab@db.example/fleet"}})",
                                                            "station.json"),
                                         "station.json");
  EXPECT_EQ(c.station.id, "cage-2");
  EXPECT_EQ(c.station.lab.accreditation_id, "D-K-12345");
  EXPECT_EQ(c.station.reference.due, "2027-03-01");
  EXPECT_DOUBLE_EQ(c.station.uncertainty.coil_constant_rel, 5e-4);
  EXPECT_EQ(c.station.uncertainty.sensor_repeatability_nT, 3.0);
  EXPECT_EQ(c.station.recalibration_interval_days, 730);
  EXPECT_EQ(configuration_from_json(c.to_json(), "stored").station, c.station);
  EXPECT_EQ(refusal(R"({"station": {"lab": {"phone": "1"}}})"),
            "bench.json: station.lab: unknown key 'phone'");
  EXPECT_EQ(refusal(R"({"station": {"uncertainty": {"residual_field_nT": -1}}})"),
            "bench.json: station.uncertainty.residual_field_nT: must be >= 0");
}

TEST(Configuration, TheTermsALabStatesAreReadStoredAndAgeWithTheReference) {
  const auto c = configuration_from_json(common::parse_json(R"({"station": {
      "reference": {"calibrated": "2025-03-01"},
      "uncertainty": {"mounting_alignment_deg": 0.05, "homogeneity_rel": 2e-4,
                      "coil_drift_rel_per_year": 1e-4,
                      "temperature_coefficient": {"scale_ppm_per_C": 300, "offset_nT_per_C": 2,
                                                  "range_C": 5}}}})",
                                                            "station.json"),
                                         "station.json");
  const auto& u = c.station.uncertainty;
  EXPECT_DOUBLE_EQ(u.mounting_alignment_deg, 0.05);
  EXPECT_DOUBLE_EQ(u.homogeneity_rel, 2e-4);
  EXPECT_DOUBLE_EQ(u.coil_drift_rel_per_year, 1e-4);
  EXPECT_DOUBLE_EQ(u.temperature_scale_ppm_per_C, 300);
  EXPECT_DOUBLE_EQ(u.temperature_offset_nT_per_C, 2);
  EXPECT_DOUBLE_EQ(u.temperature_range_C, 5);
  EXPECT_EQ(configuration_from_json(c.to_json(), "stored").station, c.station);
  // 2025-03-01 to 2026-03-01: 365 days.
  EXPECT_NEAR(analysis::reference_age_years(c.station, "2026-03-01T10:00:00Z"), 365.0 / 365.25,
              1e-12);
  EXPECT_EQ(analysis::reference_age_years(c.station, "2024-01-01"), 0.0);
  // The standard uncertainties the fit takes: bounds over √3.
  analysis::UncertaintyTerms t = u;
  t.reference_age_years = 2.0;
  const auto o = analysis::fit_options(calib::Estimator::session_referenced, t);
  EXPECT_NEAR(o.station.coil_drift_rel, 2e-4 / std::sqrt(3.0), 1e-15);
  EXPECT_NEAR(o.station.temperature_scale_rel, 1.5e-3 / std::sqrt(3.0), 1e-15);
  EXPECT_NEAR(o.station.temperature_offset_nT, 10.0 / std::sqrt(3.0), 1e-12);
  EXPECT_EQ(refusal(R"({"station": {"uncertainty": {"coil_drift_rel_per_year": 1e-4}}})"),
            "bench.json: station.uncertainty.coil_drift_rel_per_year: a drift per year needs the "
            "date it runs from: give station.reference.calibrated (YYYY-MM-DD)");
}

TEST(Configuration, ItIsStoredAsAFileWouldSayIt) {
  const auto c = configuration_from_json(
      common::parse_json(R"({"power": "none", "sim": {"seed": 7}})", "f"), "f");
  const auto back = configuration_from_json(c.to_json(), "stored");
  EXPECT_EQ(back.power, "none");
  EXPECT_EQ(back.sim, c.sim);
  EXPECT_EQ(back.source, "stored");
}

TEST(InstrumentFactory, PacingIsForTheSimulatedBenchOnly) {
  Configuration real;
  real.coil = "modbus-tcp://127.0.0.1:1";
  real.magnetometer = "hmr2300:///dev/null";
  real.power = "none";
  InstrumentOptions paced;
  paced.sim_speed = 10;
  EXPECT_THROW(check_instrument_settings(real, paced), InputError);
  paced.sim_speed = -1;
  EXPECT_THROW(check_instrument_settings(Configuration{}, paced), InputError);
}

TEST(InstrumentFactory, APacedSimulatedBenchTakesRealTime) {
  InstrumentOptions paced;
  paced.sim_speed = 100;  // 1 s of lab time in 10 ms
  // From before the clock exists: its lab time runs from its creation, so a sleep to 5 s of
  // lab time ends 50 ms after that, however long the creation took on a loaded machine.
  const auto start = std::chrono::steady_clock::now();
  auto b = make_instruments(Configuration{}, paced);
  ASSERT_TRUE(b.seed);
  b.clock->sleep_for(5.0);
  const double real_s =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  EXPECT_DOUBLE_EQ(b.clock->now_s(), 5.0);
  EXPECT_GE(real_s, 0.05 - 1e-3);
}

TEST(InstrumentFactory, TheSeedOptionReplacesTheConfiguredOne) {
  Configuration c =
      configuration_from_json(common::parse_json(R"({"sim": {"seed": 7}})", "f"), "f");
  EXPECT_EQ(*make_instruments(c).seed, 7u);
  InstrumentOptions o;
  o.seed = 99;
  EXPECT_EQ(*make_instruments(c, o).seed, 99u);
}

TEST(Configuration, ASeedBeyond64BitsIsRefusedNotStoredAsZero) {
  EXPECT_EQ(refusal(R"({"sim": {"seed": 18446744073709551616}})"),
            "bench.json: sim.seed: must be an integer 0..18446744073709551615");
  EXPECT_EQ(refusal(R"({"sim": {"seed": 18446744073709551615}})"), "accepted");
}

TEST(Configuration, SimulatedFiguresNoRealBenchCouldHaveAreRefusedAtTheirKey) {
  // An offset or noise of 1e300 nT used to pass here and fail at the fit ("paper: needs a
  // zero-field step"). The HMR2300 reads at most ±2 G: 30 000 counts of 1/15 000 G.
  const std::string scale = "must be within the sensor's full scale, ±200000 nT";
  EXPECT_EQ(refusal(R"({"sim": {"sensor": {"noise_nT": 1e300}}})"),
            "bench.json: sim.sensor.noise_nT: " + scale);
  EXPECT_EQ(refusal(R"({"sim": {"sensor": {"B0_nT": [0, 1e300, 0]}}})"),
            "bench.json: sim.sensor.B0_nT[1]: " + scale);
  EXPECT_EQ(refusal(R"({"sim": {"sensor": {"b_ij_nT": [[0,0,0],[0,0,0],[0,0,-200001]]}}})"),
            "bench.json: sim.sensor.b_ij_nT[2][2]: " + scale);
  EXPECT_EQ(refusal(R"({"sim": {"sensor": {"session_sigma_nT": 3e5}}})"),
            "bench.json: sim.sensor.session_sigma_nT: " + scale);
  EXPECT_EQ(refusal(R"({"sim": {"sensor": {"A": [[1,0,0],[0,1e9,0],[0,0,1]]}}})"),
            "bench.json: sim.sensor.A[1][1]: must be within ±2: a gain or coupling beyond it is "
            "no working sensor");
  EXPECT_EQ(refusal(R"({"sim": {"coil": {"noise_nT": 1e300}}})"),
            "bench.json: sim.coil.noise_nT: must be within the coils' field limit, 100000 nT");
  EXPECT_EQ(refusal(R"({"sim": {"coil": {"tau_s": 1e300}}})"),
            "bench.json: sim.coil.tau_s: must be at most 60 s: a field that slow never settles");
  // The station's Type-B terms too: a budget with a term of 1e300 means nothing.
  EXPECT_EQ(refusal(R"({"station": {"uncertainty": {"residual_field_nT": 1e300}}})"),
            "bench.json: station.uncertainty.residual_field_nT: must be below 200000 nT, the "
            "sensor's full scale");
  EXPECT_EQ(refusal(R"({"station": {"uncertainty": {"coil_constant_rel": 2}}})"),
            "bench.json: station.uncertainty.coil_constant_rel: must be below 1 (100 %)");
  EXPECT_EQ(refusal(R"({"station": {"uncertainty": {"orthogonality_deg": 90}}})"),
            "bench.json: station.uncertainty.orthogonality_deg: must be below 90 degrees");
  // The figures of the paper's sensor and a plausible other one pass.
  EXPECT_EQ(refusal(R"({"sim": {"sensor": {"B0_nT": [250, -880, 1500], "noise_nT": 3,
                        "b_nT": [-10, -38, -11], "A": [[1.02, -0.03, 0], [0, -0.98, 0.01],
                        [0, 0, 1]]}, "coil": {"tau_s": 0.3, "noise_nT": 0.5}}})"),
            "accepted");
}

}  // namespace
}  // namespace hb::test
