// A thermal run over the real protocols: `bench sim` serves the coil controller and the chamber
// over Modbus TCP and the HMR2300 on a pseudo-terminal, in real time; the run is killed with
// SIGKILL in its second plateau's soak, resumed at that soak, and ends with the chamber
// brought back to the room and stopped, as the chamber's own registers show.
#include <signal.h>

#include <nlohmann/json.hpp>

#include "bench_sim_process.hpp"
#include "hb/modbus/chamber.hpp"
#include "hb/modbus/endpoint.hpp"
#include "test_resume_support.hpp"

namespace hb::e2e {
namespace {

using nlohmann::json;

class ThermalRealProtocols : public ProcessTest {};

TEST_F(ThermalRealProtocols, KilledMidSoakAndResumedOverModbusAndThePty) {
  // A chamber quicker than a real one (lags of 1 s), so the run takes a minute of real time.
  spit(dir_ / "sim.json",
       json{{"sim", {{"seed", 7}, {"chamber", {{"tau_s", 1.0}, {"dut_tau_s", 1.0}}}}}}.dump());
  SimProcess sim(dir_, (dir_ / "sim.json").string(), {"--chamber-listen", "127.0.0.1:0"});
  ASSERT_NE(sim.chamber_uri(), "-") << sim.ready_line();
  spit(dir_ / "bench.json", json{{"coil", sim.coil_uri()},
                                 {"magnetometer", sim.mag_uri()},
                                 {"power", "coil-relay"},
                                 {"chamber", sim.chamber_uri()},
                                 {"sim", {{"chamber", {{"tau_s", 1.0}}}}}}
                                .dump());
  // Two plateaus near the room, each: its soak, a power cycle, a zero-field session and six
  // sweep dwells (steps 0-8 and 9-17).
  spit(dir_ / "thermal.json", R"({"recipe": "thermal-quick", "format_version": 1,
    "sensor": {"model": "HMR2300R", "rate_hz": 10, "format": "ascii"},
    "defaults": {"settle_s": 1.5, "samples": 20},
    "limits": {"max_field_nT": 10000},
    "steps": [{"temperature": {"plateaus_C": [26, 29], "ramp_C_per_min": 60,
      "soak": {"within_C": 0.3, "stable_min": 0.1, "dut_lag_min": 0.05},
      "steps": [{"zero_field": {"sessions": 1, "power_cycle": true, "off_s": 0.5, "on_s": 1.0,
                                "duration_s": 3}},
                {"axis_sweep": {"axes": ["x", "y", "z"], "levels_nT": [2000, 5000]}}]}}],
    "analysis": {"model": "paper"}})");
  const pid_t pid = spawn(
      {"--config", "bench.json", "run", "thermal.json", "--db", "bench.db", "--quiet", "--yes"},
      dir_ / "run.out", dir_ / "run.err");
  kill_after_steps(pid, dir_ / "bench.db", 9);  // plateau 1 done: killed in plateau 2's soak
  {
    Query q(dir_ / "bench.db");
    EXPECT_EQ(q.text("SELECT min(idx) FROM steps WHERE status <> 'completed'"), "9")
        << slurp(dir_ / "run.err");
  }
  // A host that dies leaves the chamber running at its setpoint, as a real controller does.
  const auto r = bench("resume 1 --db bench.db --quiet --yes");
  ASSERT_EQ(r.exit_code, 0) << r.out << r.err;
  Query q(dir_ / "bench.db");
  EXPECT_EQ(q.text("SELECT status FROM runs WHERE id = 1"), "completed");
  EXPECT_NE(q.text("SELECT message FROM events WHERE kind = 'resumed'").find("at step 9"),
            std::string::npos);
  EXPECT_EQ(q.text("SELECT count(*) FROM step_temperatures WHERE plateau = 1 AND "
                   "abs(dut_C - 29) <= 0.3"),
            "7");
  // The chamber, read over its protocol: brought to 23 °C and stopped.
  modbus::ModbusChamber chamber(modbus::parse_endpoint_uri(sim.chamber_uri()), {-40.0, 85.0});
  EXPECT_EQ(chamber.setpoint_C(), 23.0);
  EXPECT_FALSE(chamber.status().running);
  EXPECT_EQ(sim.stop(), 0);
}

}  // namespace
}  // namespace hb::e2e
