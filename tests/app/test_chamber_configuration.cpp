// The chamber in the bench configuration: what is refused and where it says so, and the
// in-process chamber the factory makes, limited to the sensor's operating range.
#include <cmath>

#include "hb/app/configuration.hpp"
#include "hb/app/instrument_factory.hpp"
#include "hb/app/plan_summary.hpp"
#include "hb/app/session.hpp"
#include "hb/calib/uncertainty.hpp"
#include "hb/common/errors.hpp"
#include "run_fixture.hpp"

namespace hb::test {
namespace {

std::string chamber_refusal(const std::string& text) {
  try {
    configuration_from_json(common::parse_json(text, "bench.json"), "bench.json");
  } catch (const InputError& e) {
    return e.what();
  } catch (const common::JsonError& e) {
    return e.what();
  }
  return "accepted";
}

TEST(ChamberConfiguration, RefusalsNameTheKey) {
  EXPECT_NE(chamber_refusal(R"({"chamber": "modbus-udp://h"})")
                .find("bench.json: chamber: modbus URI 'modbus-udp://h': unknown scheme"),
            std::string::npos);
  EXPECT_NE(chamber_refusal(R"({"chamber": "modbus-tcp://h"})")
                .find("chamber: the in-process simulated sensor sits in the in-process chamber"),
            std::string::npos);
  EXPECT_NE(chamber_refusal(R"({"coil": "modbus-tcp://h", "magnetometer": "hmr2300:///dev/x",
                               "power": "none", "chamber": "sim"})")
                .find("chamber: 'sim' is the in-process chamber"),
            std::string::npos);
  EXPECT_NE(chamber_refusal(R"({"chamber_safe_C": 80})")
                .find("bench.json: chamber_safe_C: must be a room's temperature, 10 to 35 °C"),
            std::string::npos);
  EXPECT_NE(chamber_refusal(R"({"sim": {"chamber": {"min_C": 50, "max_C": 10}}})")
                .find("sim.chamber: min_C must be below max_C"),
            std::string::npos);
  EXPECT_NE(chamber_refusal(R"({"sim": {"sensor": {"tempco": {"offset": [1, 2, 3]}}}})")
                .find("unknown key 'offset'"),
            std::string::npos);
  EXPECT_EQ(chamber_refusal(R"({"coil": "modbus-tcp://h", "magnetometer": "hmr2300:///dev/x",
                               "power": "none", "chamber": "modbus-rtu:///dev/ttyS1?unit=3"})"),
            "accepted");
}

TEST(ChamberConfiguration, TheInProcessChamberKeepsToTheSensorsOperatingRange) {
  app::Configuration config = app::configuration_from_json(
      common::parse_json(R"({"chamber": "sim", "chamber_safe_C": 21.5})", "bench.json"),
      "bench.json");
  EXPECT_EQ(config.to_json().at("chamber"), "sim");
  EXPECT_EQ(config.to_json().at("chamber_safe_C"), 21.5);
  auto b = app::make_instruments(config);
  ASSERT_NE(b.chamber, nullptr);
  EXPECT_EQ(b.chamber_safe_C, 21.5);
  // The simulated controller takes -70..180 °C; the HMR2300 works at -40..85 °C.
  EXPECT_EQ(b.chamber->setpoint_range_C().min_C, -40.0);
  EXPECT_EQ(b.chamber->setpoint_range_C().max_C, 85.0);
  EXPECT_THROW(b.chamber->set_setpoint_C(90.0), instruments::InstrumentError);
  // Without "chamber" there is none.
  EXPECT_EQ(app::make_instruments(app::Configuration{}).chamber, nullptr);
}

}  // namespace
}  // namespace hb::test

namespace hb::test {
namespace {

// bench check's prediction for the shipped thermal recipe, from the physics of its design:
// each plateau's B0 is the mean of 6 power-up offsets (σ 3 nT each, 5 dof), so a slope over
// −20..60 °C in steps of 20 has u = (3/√6)/√Σ(T − T̄)² = 1.2247/√4000 nT/°C, its dof by
// Welch–Satterthwaite over the four plateaus that weigh (as 2, 1, 1, 2) 100·5/34, and
// U = t·u. The zero-field readings' own noise adds 0.3 % to u.
TEST(ChamberConfiguration, BenchCheckPredictsTheThermalRecipesCoefficients) {
  const auto recipe =
      app::load_recipe(std::string(HB_SOURCE_DIR) + "/recipes/hmr2300-thermal.json");
  const auto summary = app::plan_summary(recipe, app::Configuration{});
  const auto& t = summary.at("predicted").at("tempco");
  ASSERT_EQ(t.at("plateaus_C").size(), 5u) << t;
  const double expected =
      calib::coverage_factor(500.0 / 34.0) * 3.0 / std::sqrt(6.0) / std::sqrt(4000.0);
  for (int i = 0; i < 3; ++i) {
    const double U = t.at("expanded_uncertainties").at("offset_nT_per_C")[i];
    EXPECT_NEAR(U, expected, 0.01 * expected) << "axis " << i;
    EXPECT_LE(U, 0.1);  // the recipe's target
    EXPECT_LE(t.at("expanded_uncertainties").at("scale_ppm_per_C")[i].get<double>(), 2.0);
  }
}

}  // namespace
}  // namespace hb::test
