#pragma once
// The bench configuration file (--config, JSON): which instruments to use and, for the
// simulated ones, the simulated truth. Command-line flags override the file.
#include <optional>
#include <string>

#include <nlohmann/json.hpp>

#include "hb/sim/physics.hpp"

namespace hb::bench {

struct BenchConfig {
  std::string coil = "sim";          // sim | modbus-tcp://… | modbus-rtu://…
  std::string magnetometer = "sim";  // sim | hmr2300://…
  std::string power = "sim";         // sim | coil-relay | none
  sim::SimConfig sim;
  nlohmann::json raw = nlohmann::json::object();  // stored with the run

  bool all_simulated() const { return coil == "sim" && magnetometer == "sim"; }
};

// Throws UsageError ("bench.json: sim.sensor.A[0][1]: must be a number").
BenchConfig load_bench_config(const std::optional<std::string>& path);
// The same from parsed JSON; `where` names its origin in errors (a file, or a stored run).
BenchConfig bench_config_from_json(const nlohmann::json& j, const std::string& where);

}  // namespace hb::bench
