#include <gtest/gtest.h>

#include <nlohmann/json.hpp>

#include "hb/sim/sim_config.hpp"

namespace hb::sim {
namespace {

using nlohmann::json;

std::string error_of(const json& j) {
  try {
    sim_config_from_json(j, "bench.json");
  } catch (const common::JsonError& e) {
    return e.what();
  }
  return "no error";
}

TEST(SimConfig, EmptyObjectKeepsTheDefaults) {
  const SimConfig c = sim_config_from_json(json::object(), "bench.json");
  const SimConfig d;
  EXPECT_EQ(c.seed, d.seed);
  EXPECT_EQ(c.sensor.serial, "SIM-0001");
  EXPECT_EQ(c.sensor.B0_nT, d.sensor.B0_nT);
  EXPECT_EQ(c.sensor.A, d.sensor.A);
  EXPECT_EQ(c.sensor.b_ij_nT, d.sensor.b_ij_nT);
  EXPECT_DOUBLE_EQ(c.coil.tau_s, 0.3);
}

TEST(SimConfig, ParsesEveryKey) {
  const json j = json::parse(R"({"seed": 99,
    "sensor": {"serial": "DUT-7", "B0_nT": [1, 2, 3], "A": [[1,0,0],[0,2,0],[0,0,3]],
               "noise_nT": 0, "session_sigma_nT": 1.5, "quantize": false,
               "b_ij_nT": [[1,2,3],[4,5,6],[7,8,9]]},
    "coil": {"tau_s": 0.1, "noise_nT": 0.25}})");
  const SimConfig c = sim_config_from_json(j, "bench.json");
  EXPECT_EQ(c.seed, 99u);
  EXPECT_EQ(c.sensor.serial, "DUT-7");
  EXPECT_EQ(c.sensor.B0_nT, (Vec3{1, 2, 3}));
  EXPECT_DOUBLE_EQ(c.sensor.A[1][1], 2.0);
  EXPECT_DOUBLE_EQ(c.sensor.b_ij_nT[2][0], 7.0);
  EXPECT_FALSE(c.sensor.quantize);
  EXPECT_DOUBLE_EQ(c.sensor.session_sigma_nT, 1.5);
  EXPECT_DOUBLE_EQ(c.coil.tau_s, 0.1);
  EXPECT_DOUBLE_EQ(c.coil.noise_nT, 0.25);
}

TEST(SimConfig, RowSumsAreSplitEvenly) {
  const SimConfig c =
      sim_config_from_json(json::parse(R"({"sensor": {"b_nT": [-9, 3, 0]}})"), "bench.json");
  for (std::size_t j = 0; j < 3; ++j) {
    EXPECT_DOUBLE_EQ(c.sensor.b_ij_nT[0][j], -3.0);
    EXPECT_DOUBLE_EQ(c.sensor.b_ij_nT[1][j], 1.0);
    EXPECT_DOUBLE_EQ(c.sensor.b_ij_nT[2][j], 0.0);
  }
}

TEST(SimConfig, ErrorsNameTheFileAndThePath) {
  EXPECT_EQ(error_of(json::parse(R"({"sensor": {"b_nT": [1,2,3],
                                      "b_ij_nT": [[0,0,0],[0,0,0],[0,0,0]]}})")),
            "bench.json: sim.sensor: give b_ij_nT or b_nT, not both");
  EXPECT_EQ(error_of(json::parse(R"({"sensor": {"A": [[1,0,0],[0,1,"x"],[0,0,1]]}})")),
            "bench.json: sim.sensor.A[1][2]: must be a number, not a string");
  EXPECT_EQ(error_of(json::parse(R"({"sensor": {"gain": 2}})")),
            "bench.json: sim.sensor: unknown key 'gain'");
  EXPECT_EQ(error_of(json::parse(R"({"speed": 2})")),
            "bench.json: sim: unknown key 'speed' (did you mean seed?)");
  EXPECT_EQ(error_of(json::parse(R"({"coil": {"tau_s": 0}})")),
            "bench.json: sim.coil.tau_s: must be > 0");
  EXPECT_EQ(error_of(json::parse(R"({"sensor": {"noise_nT": -1}})")),
            "bench.json: sim.sensor.noise_nT: must be >= 0");
  EXPECT_EQ(error_of(json::parse(R"({"seed": -3})")),
            "bench.json: sim.seed: must be an integer 0 or more");
  EXPECT_EQ(error_of(json::parse(R"({"sensor": {"B0_nT": [1, 2]}})")),
            "bench.json: sim.sensor.B0_nT: must be an array of 3 numbers [x, y, z]");
  EXPECT_EQ(error_of(json::parse(R"({"sensor": {"quantize": 1}})")),
            "bench.json: sim.sensor.quantize: must be true or false, not a number");
  EXPECT_EQ(error_of(json::array()), "bench.json: sim: must be an object, not an array");
}

}  // namespace
}  // namespace hb::sim
