// Reports at scale: `bench report --serial` and `bench runs --serial` as a user runs them,
// on a database with one calibration of a serial and on one with 10 000, side by side. The
// serial's report and listing must cost about the same however many runs it has: a history
// of fixed length, narrow queries and indexes.
//
//   ./build/bin/bench_reports_at_scale
//
// The 10 000 runs are copies of a real calibration run's rows (run, fits, validations,
// certificate) without their samples, which neither a history nor a listing reads; the
// reported run is the real one, with all its samples.
#include <benchmark/benchmark.h>
#include <sqlite3.h>

#include <cstdlib>
#include <filesystem>
#include <stdexcept>
#include <string>

namespace {

namespace fs = std::filesystem;

const fs::path kDir = fs::temp_directory_path() / "hb-bench-reports-at-scale";

void exec(sqlite3* db, const std::string& sql) {
  char* error = nullptr;
  if (sqlite3_exec(db, sql.c_str(), nullptr, nullptr, &error) != SQLITE_OK) {
    const std::string what = error ? error : "?";
    sqlite3_free(error);
    throw std::runtime_error(sql.substr(0, 60) + ": " + what);
  }
}

void shell(const std::string& cmd) {
  if (std::system(cmd.c_str()) != 0) throw std::runtime_error("failed: " + cmd);
}

// one.db: a single paper calibration of SIM-0001. many.db: the same, plus `copies` older
// calibrations of the serial.
void make_databases(int copies) {
  fs::remove_all(kDir);
  fs::create_directories(kDir);
  shell("cd '" + kDir.string() + "' && '" + HB_BENCH_EXE + "' run '" + HB_SOURCE_DIR +
        "/recipes/hmr2300-paper.json' --db one.db --report-dir r --quiet > /dev/null 2>&1");
  fs::copy_file(kDir / "one.db", kDir / "many.db");
  sqlite3* db = nullptr;
  sqlite3_open((kDir / "many.db").c_str(), &db);
  exec(db, "BEGIN");
  exec(db, "CREATE TEMP TABLE n (k INTEGER PRIMARY KEY)");
  exec(db, "WITH RECURSIVE c(k) AS (SELECT 1 UNION ALL SELECT k + 1 FROM c WHERE k < " +
               std::to_string(copies) + ") INSERT INTO n SELECT k FROM c");
  // Copies started before the real run, so it stays the serial's latest calibration.
  exec(db,
       "INSERT INTO runs (id, uuid, recipe_name, recipe_text, recipe_sha256, config_json, "
       "coil_model, coil_serial, coil_firmware, mag_model, mag_serial, mag_firmware, dut_serial, "
       "operator, software_version, seed, started_at, ended_at, status, reason, owner_pid, "
       "lease_until, purpose, customer) "
       "SELECT 1 + n.k, uuid || '-' || n.k, recipe_name, recipe_text, recipe_sha256, config_json, "
       "coil_model, coil_serial, coil_firmware, mag_model, mag_serial, mag_firmware, dut_serial, "
       "operator, software_version, seed, "
       "strftime('%Y-%m-%dT%H:%M:%fZ', '2020-01-01', '+' || n.k || ' minutes'), "
       "strftime('%Y-%m-%dT%H:%M:%fZ', '2020-01-01', '+' || (n.k + 30) || ' minutes'), "
       "status, reason, owner_pid, lease_until, purpose, customer FROM runs, n WHERE runs.id = 1");
  exec(db,
       "INSERT INTO fits (run_id, model, created_at, software_version, parameters_json, B0_x_nT, "
       "B0_y_nT, B0_z_nT, b_x_nT, b_y_nT, b_z_nT, cond_A) "
       "SELECT 1 + n.k, model, created_at, software_version, parameters_json, B0_x_nT, B0_y_nT, "
       "B0_z_nT, b_x_nT, b_y_nT, b_z_nT, cond_A FROM fits, n WHERE fits.run_id = 1 "
       "ORDER BY n.k, fits.id");
  exec(db,
       "INSERT INTO validations (fit_id, run_id, model, created_at, limit_per_axis_nT, passed, "
       "max_axis_error_nT, mean_modulus_nT, max_modulus_nT, vectors_json) "
       "SELECT f.id, f.run_id, v.model, v.created_at, v.limit_per_axis_nT, v.passed, "
       "v.max_axis_error_nT, v.mean_modulus_nT, v.max_modulus_nT, v.vectors_json "
       "FROM fits f JOIN validations v ON v.run_id = 1 AND v.model = f.model WHERE f.run_id > 1");
  exec(db,
       "INSERT INTO certificates (run_id, number, issued_at) SELECT 1 + n.k, 'COPY-' || n.k, "
       "'2020-01-01T00:00:00Z' FROM n");
  exec(db, "COMMIT");
  exec(db, "ANALYZE");
  sqlite3_close(db);
}

void timed(benchmark::State& state, const std::string& db, const std::string& command) {
  const std::string cmd = "cd '" + kDir.string() + "' && '" + HB_BENCH_EXE + "' " + command +
                          " --db " + db + " > /dev/null 2>&1";
  for (auto _ : state) {
    if (std::system(cmd.c_str()) != 0) {
      state.SkipWithError(("failed: " + cmd).c_str());
      break;
    }
  }
}

void BM_ReportOfTheSerial(benchmark::State& state) {
  timed(state, state.range(0) == 1 ? "one.db" : "many.db",
        "report --serial SIM-0001 --format json");
  state.SetLabel(std::to_string(state.range(0)) + " run(s) of the serial");
}
void BM_ReportOfTheSerialAsPdf(benchmark::State& state) {
  timed(state, state.range(0) == 1 ? "one.db" : "many.db",
        "report --serial SIM-0001 --format pdf --out /dev/null");
  state.SetLabel(std::to_string(state.range(0)) + " run(s) of the serial");
}
void BM_RunsOfTheSerial(benchmark::State& state) {
  timed(state, state.range(0) == 1 ? "one.db" : "many.db", "runs --serial SIM-0001");
  state.SetLabel(std::to_string(state.range(0)) + " run(s) of the serial");
}

constexpr int kCopies = 9999;

BENCHMARK(BM_ReportOfTheSerial)
    ->Arg(1)
    ->Arg(kCopies + 1)
    ->Unit(benchmark::kMillisecond)
    ->UseRealTime();
BENCHMARK(BM_ReportOfTheSerialAsPdf)
    ->Arg(1)
    ->Arg(kCopies + 1)
    ->Unit(benchmark::kMillisecond)
    ->UseRealTime();
BENCHMARK(BM_RunsOfTheSerial)
    ->Arg(1)
    ->Arg(kCopies + 1)
    ->Unit(benchmark::kMillisecond)
    ->UseRealTime();

}  // namespace

int main(int argc, char** argv) {
  make_databases(kCopies);
  benchmark::Initialize(&argc, argv);
  benchmark::RunSpecifiedBenchmarks();
  benchmark::Shutdown();
  fs::remove_all(kDir);
  return 0;
}
