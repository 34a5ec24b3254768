// The real drivers against `bench sim` in another process: Modbus TCP on loopback
// and the HMR2300 on a pseudo-terminal, in real time, through `bench run`.
#include <fcntl.h>
#include <signal.h>
#include <spawn.h>
#include <sys/wait.h>
#include <unistd.h>

#include <chrono>
#include <nlohmann/json.hpp>
#include <thread>

#include <sqlite3.h>

#include "bench_sim_process.hpp"
#include "e2e_support.hpp"
#include "hb/calib/design.hpp"
#include "hb/modbus/coil_controller.hpp"
#include "hb/modbus/packing.hpp"

namespace hb::e2e {
namespace {

using nlohmann::json;

calib::Vec3 vec(const json& j) {
  return {j[0].get<double>(), j[1].get<double>(), j[2].get<double>()};
}

class RealProtocols : public BenchTest {
 protected:
  // A sensor whose truth is not the paper's, so the run must really measure it.
  void write_sim_config() {
    json sensor = {{"serial", "PTY-0042"},
                   {"B0_nT", {310.0, -1250.0, 760.0}},
                   {"b_nT", {-9.0, 15.0, 6.0}},
                   {"A", {{1.012, 0.018, -0.011}, {-0.009, 0.979, 0.024}, {0.015, -0.031, 1.006}}}};
    spit(dir_ / "sim.json", json{{"sim", {{"seed", 5}, {"sensor", sensor}}}}.dump());
  }

  // The quick recipe's design (2 levels, 20 samples, 2 sessions of 30 samples) gives the σ;
  // 4σ as in test_paper_run.cpp. B0 also carries the two sessions' δ (σ 3 nT each).
  void expect_recovered(const json& doc) {
    calib::PaperDesign d;
    d.levels_nT = {2000.0, 5000.0};
    d.samples_per_step = 20;
    calib::Mat3 A;
    A << 1.012, 0.018, -0.011, -0.009, 0.979, 0.024, 0.015, -0.031, 1.006;
    d.sample_sigma_nT =
        calib::effective_sample_sigma_nT(5.0, 100000.0 / 15000.0, 0.5, A).maxCoeff();
    d.sessions = 2;
    d.samples_per_session = 30;
    d.session_sigma_nT = 3.0;
    const auto s = calib::predict_paper_sigmas(d);
    const auto& p = doc.at("parameters");
    const calib::Vec3 B0 = vec(p.at("B0_nT")), b = vec(p.at("b_nT"));
    const calib::Vec3 B0_truth(310.0, -1250.0, 760.0), b_truth(-9.0, 15.0, 6.0);
    for (int i = 0; i < 3; ++i) {
      EXPECT_NEAR(B0[i], B0_truth[i], 4 * s.B0_nT[i]) << "B0 " << i;
      EXPECT_NEAR(b[i], b_truth[i], 4 * s.b_nT[i]) << "b " << i;
      const calib::Vec3 row = vec(p.at("A")[static_cast<std::size_t>(i)]);
      for (int j = 0; j < 3; ++j) EXPECT_NEAR(row[j], A(i, j), 4 * s.A(i, j)) << "A " << i << j;
    }
  }
};

TEST_F(RealProtocols, QuickRecipeOverModbusTcpAndAsciiPtyRecoversTheSensor) {
  write_sim_config();
  SimProcess sim(dir_, (dir_ / "sim.json").string());
  const auto r =
      bench("run " + quote(repo("recipes/quick.json")) + " --coil " + quote(sim.coil_uri()) +
            " --mag " + quote(sim.mag_uri()) + " --power coil-relay --db bench.db --quiet");
  ASSERT_EQ(r.exit_code, 0) << r.out << r.err;
  // The serial is the sensor's own answer to *00#, not a flag.
  const auto doc = json::parse(slurp(report_of("reports", 1, ".json")));
  EXPECT_EQ(doc.at("serial"), "PTY-0042");
  EXPECT_EQ(doc.at("run").at("instruments").at("coil").at("model"), "VMS-12");
  expect_recovered(doc);
  // The run left the coils safe: the simulator stops cleanly and removes its link.
  EXPECT_EQ(sim.stop(), 0);
  EXPECT_FALSE(std::filesystem::exists(sim.link()));
}

TEST_F(RealProtocols, BinaryFormatFromAConfigFileGivesTheSameCalibration) {
  write_sim_config();
  SimProcess sim(dir_, (dir_ / "sim.json").string());
  auto recipe = json::parse(slurp(repo("recipes/quick.json")));
  recipe["sensor"]["format"] = "binary";
  recipe["sensor"]["rate_hz"] = 20;
  spit(dir_ / "quick-binary.json", recipe.dump(2));
  // The instruments by URI in the configuration file instead of flags.
  spit(dir_ / "bench.json",
       json{{"coil", sim.coil_uri()}, {"magnetometer", sim.mag_uri()}, {"power", "coil-relay"}}
           .dump());
  const auto r = bench("run quick-binary.json --config bench.json --db bench.db --quiet");
  ASSERT_EQ(r.exit_code, 0) << r.out << r.err;
  const auto doc = json::parse(slurp(report_of("reports", 1, ".json")));
  expect_recovered(doc);
}

TEST_F(RealProtocols, UnreachableInstrumentsExitThreeNamingTheEndpoint) {
  write_sim_config();
  SimProcess sim(dir_, (dir_ / "sim.json").string());
  const std::string recipe = quote(repo("recipes/quick.json"));
  // Nothing listens on port 1: connection refused, retried once, then reported.
  const auto coil = bench("run " + recipe + " --coil modbus-tcp://127.0.0.1:1?unit=1 --mag " +
                          quote(sim.mag_uri()) + " --power coil-relay --db bench.db --quiet");
  EXPECT_EQ(coil.exit_code, 3) << coil.out << coil.err;
  EXPECT_NE(coil.err.find("127.0.0.1:1"), std::string::npos) << coil.err;
  const auto mag =
      bench("run " + recipe + " --coil " + quote(sim.coil_uri()) +
            " --mag hmr2300:///nonexistent/tty --power coil-relay --db bench.db --quiet");
  EXPECT_EQ(mag.exit_code, 3) << mag.out << mag.err;
  EXPECT_NE(mag.err.find("/nonexistent/tty"), std::string::npos) << mag.err;
  // A malformed URI is bad input, refused before anything is opened.
  const auto bad =
      bench("run " + recipe +
            " --coil modbus-tcp://127.0.0.1:99999 --mag hmr2300:///dev/null --db bench.db");
  EXPECT_EQ(bad.exit_code, 2) << bad.err;
  EXPECT_NE(bad.err.find("coil:"), std::string::npos) << bad.err;
  // No run was stored for instruments that could not be reached.
  EXPECT_FALSE(std::filesystem::exists(dir_ / "reports"));
}

long long count(const std::filesystem::path& db, const std::string& sql) {
  sqlite3* h = nullptr;
  long long v = -1;
  if (sqlite3_open_v2(db.c_str(), &h, SQLITE_OPEN_READONLY, nullptr) == SQLITE_OK) {
    sqlite3_busy_timeout(h, 2000);
    sqlite3_stmt* st = nullptr;
    if (sqlite3_prepare_v2(h, sql.c_str(), -1, &st, nullptr) == SQLITE_OK &&
        sqlite3_step(st) == SQLITE_ROW)
      v = sqlite3_column_int64(st, 0);
    sqlite3_finalize(st);
  }
  sqlite3_close(h);
  return v;
}

TEST_F(RealProtocols, CtrlCDuringARealTimeRunLeavesTheCoilsAtZeroWithOutputOff) {
  write_sim_config();
  SimProcess sim(dir_, (dir_ / "sim.json").string());
  const auto db = dir_ / "bench.db";
  std::vector<std::string> args = {HB_BENCH_EXE,  "run",          repo("recipes/quick.json"),
                                   "--coil",      sim.coil_uri(), "--mag",
                                   sim.mag_uri(), "--power",      "coil-relay",
                                   "--db",        db.string(),    "--quiet"};
  std::vector<char*> argv;
  for (auto& a : args) argv.push_back(a.data());
  argv.push_back(nullptr);
  posix_spawn_file_actions_t actions;
  posix_spawn_file_actions_init(&actions);
  posix_spawn_file_actions_addopen(&actions, 1, (dir_ / "run.out").c_str(),
                                   O_WRONLY | O_CREAT | O_TRUNC, 0644);
  posix_spawn_file_actions_addopen(&actions, 2, (dir_ / "run.err").c_str(),
                                   O_WRONLY | O_CREAT | O_TRUNC, 0644);
  pid_t pid = -1;
  ASSERT_EQ(posix_spawn(&pid, HB_BENCH_EXE, &actions, nullptr, argv.data(), environ), 0);
  posix_spawn_file_actions_destroy(&actions);

  // Ctrl-C once the sweep has started, so the coils carry a field when it arrives.
  const auto deadline = std::chrono::steady_clock::now() + std::chrono::seconds(60);
  while (std::chrono::steady_clock::now() < deadline &&
         count(db, "SELECT count(*) FROM steps WHERE role = 'fit' AND status <> 'pending'") < 1)
    std::this_thread::sleep_for(std::chrono::milliseconds(100));
  std::this_thread::sleep_for(std::chrono::milliseconds(700));
  kill(pid, SIGINT);
  int status = 0;
  waitpid(pid, &status, 0);
  ASSERT_TRUE(WIFEXITED(status));
  EXPECT_EQ(WEXITSTATUS(status), 3) << slurp(dir_ / "run.err");

  EXPECT_EQ(count(db, "SELECT count(*) FROM runs WHERE id = 1 AND status = 'aborted'"), 1);
  // The samples recorded stay recorded: every completed step is whole.
  EXPECT_GT(
      count(db, "SELECT count(*) FROM steps WHERE status = 'completed' AND role = 'zero_field'"),
      0);
  EXPECT_EQ(
      count(db,
            "SELECT count(*) FROM steps s WHERE s.status = 'completed' AND s.kind = 'dwell' AND "
            "s.samples_planned <> (SELECT count(*) FROM samples m WHERE m.step_id = s.id AND "
            "m.valid = 1)"),
      0);

  // The simulator's own view: setpoint zero, output off, field decayed to the safe state's 50 nT.
  auto clock = instruments::make_real_clock();
  auto connection =
      std::make_shared<modbus::Connection>(modbus::parse_endpoint_uri(sim.coil_uri()));
  modbus::ModbusCoilController coil(connection, *clock);
  const auto st = coil.status();
  EXPECT_FALSE(st.output_on);
  const auto setpoint =
      modbus::unpack_vec3_float32(connection->read_holding_registers("test", 0, 6));
  const auto field = coil.read_field();
  for (int i = 0; i < 3; ++i) {
    EXPECT_EQ(setpoint[static_cast<std::size_t>(i)], 0.0);
    EXPECT_LT(std::abs(field[static_cast<std::size_t>(i)]), 50.0);
  }
}

}  // namespace
}  // namespace hb::e2e
