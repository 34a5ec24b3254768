// A thermal run killed with SIGKILL during a plateau's soak (the in-process simulated bench,
// paced) resumes at that plateau: the chamber is brought to it again before its dwells, and
// the run ends with the whole calibration.
#include "test_resume_support.hpp"

namespace hb::e2e {
namespace {

class ThermalKill : public ProcessTest {};

TEST_F(ThermalKill, AKillMidSoakResumesAtThatPlateau) {
  spit(dir_ / "bench.json", R"({"chamber": "sim", "sim": {"sensor": {"tempco": {
         "offset_nT_per_C": [1.0, -1.5, 2.0], "scale_ppm_per_C": [150, 200, -120]}}}})");
  // 16 507 s of lab time at 4000×: about 4 s; plateau 1 is steps 0-29, the soak of plateau 2
  // (40 min of lab time, 0.6 s here) is step 30.
  const pid_t pid = spawn({"--config", "bench.json", "run", repo("recipes/hmr2300-thermal.json"),
                           "--db", "bench.db", "--quiet", "--sim-speed", "4000"},
                          dir_ / "run.out", dir_ / "run.err");
  kill_after_steps(pid, dir_ / "bench.db", 30);
  int first_open = 0;
  {
    Query q(dir_ / "bench.db");
    first_open = std::stoi(q.text("SELECT min(idx) FROM steps WHERE status <> 'completed'"));
    EXPECT_EQ(q.text("SELECT label FROM steps WHERE idx = 30"), "soak at 0 °C (plateau 2/5)");
  }
  // Killed in plateau 2: its soak, or one of its steps if the kill came late.
  ASSERT_GE(first_open, 30);
  ASSERT_LT(first_open, 60);
  const auto r = bench("resume 1 --db bench.db --quiet --sim-speed 4000");
  ASSERT_EQ(r.exit_code, 0) << r.out << r.err;
  Query q(dir_ / "bench.db");
  EXPECT_EQ(q.text("SELECT status FROM runs WHERE id = 1"), "completed");
  const std::string resumed = q.text("SELECT message FROM events WHERE kind = 'resumed'");
  EXPECT_NE(resumed.find("at step " + std::to_string(first_open)), std::string::npos) << resumed;
  if (first_open > 30) {  // resumed inside the plateau: its soak is done again first
    EXPECT_NE(q.text("SELECT message FROM events WHERE kind = 'warning'")
                  .find("resumed inside plateau 2"),
              std::string::npos);
  }
  // The chamber was back at the plateau for every dwell of it after the resume: its room
  // temperature after the restart would show here as 23 °C.
  EXPECT_EQ(q.text("SELECT count(*) FROM step_temperatures t JOIN steps s ON s.id = t.step_id "
                   "WHERE s.run_id = 1 AND t.plateau = 1 AND abs(t.dut_C) > 0.3"),
            "0");
  EXPECT_EQ(q.text("SELECT count(*) FROM step_temperatures"), std::to_string(5 * 23));
  EXPECT_EQ(q.text("SELECT count(*) FROM steps WHERE status = 'completed'"), "150");
  // The end left the chamber safe, and the report has its temperature model.
  EXPECT_NE(q.text("SELECT group_concat(message, '|') FROM events WHERE kind = 'safe-state'")
                .find("chamber: setpoint 23.0 °C"),
            std::string::npos);
  const auto doc = nlohmann::json::parse(slurp(report_of("reports", 1)));
  EXPECT_TRUE(doc.at("parameters").contains("tempco"));
}

}  // namespace
}  // namespace hb::e2e
