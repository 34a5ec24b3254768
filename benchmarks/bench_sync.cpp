// The fleet's central store (docs/fleet.md), on a throwaway PostgreSQL cluster started here:
//  - BM_SyncPaperRuns: `bench sync` of paper runs (16 430 samples each), in samples per second,
//    from the bench's SQLite file to committed central rows;
//  - BM_PlainCopySamples: the same samples as one plain COPY into the same table, the
//    ceiling a sync can approach;
//  - BM_ReportSerialFromCentral: the report of a serial with 10 000 runs in the store (100
//    serials, so its history has 100 calibrations), as `bench report --serial` builds it;
//  - BM_ResyncNothingNew: a sync of those 10 000 runs again, every one already present.
#include <benchmark/benchmark.h>
#include <sqlite3.h>

#include <chrono>
#include <cstdlib>
#include <filesystem>
#include <stdexcept>

#include "hb/db/pg/central.hpp"
#include "hb/db/store.hpp"
#include "hb/report/report.hpp"
#include "pg_cluster.hpp"

namespace {

using hb::db::pg::CentralStore;
using hb::fleet_test::PgCluster;
using hb::fleet_test::sh_quote;

// The benchmark's own folder, removed at exit (a plain global: a function's static could be
// destroyed before the clean-up ran).
struct WorkDir {
  std::filesystem::path path;
  WorkDir()
      : path(std::filesystem::temp_directory_path() /
             ("hb-bench-sync-" + std::to_string(getpid()))) {
    std::filesystem::create_directories(path);
  }
  ~WorkDir() {
    std::error_code ec;
    std::filesystem::remove_all(path, ec);
  }
} g_work;

const std::filesystem::path& work_dir() { return g_work.path; }

void run_bench(const std::string& args) {
  const std::string cmd = "cd " + sh_quote(work_dir().string()) + " && " + sh_quote(HB_BENCH_EXE) +
                          " " + args + " >/dev/null 2>&1";
  const int rc = std::system(cmd.c_str());
  if (!WIFEXITED(rc) || WEXITSTATUS(rc) > 1) throw std::runtime_error("failed: bench " + args);
}

void sqlite_exec(const std::filesystem::path& db, const std::string& sql) {
  sqlite3* h = nullptr;
  sqlite3_open(db.c_str(), &h);
  char* err = nullptr;
  const int rc = sqlite3_exec(h, sql.c_str(), nullptr, nullptr, &err);
  const std::string why = err ? err : "";
  sqlite3_free(err);
  sqlite3_close(h);
  if (rc != SQLITE_OK) throw std::runtime_error(why);
}

constexpr int kPaperRuns = 8;

// A bench database with kPaperRuns runs of the paper's procedure, made once.
const std::filesystem::path& paper_db() {
  static const std::filesystem::path db = [] {
    const auto path = work_dir() / "paper.db";
    for (int i = 0; i < kPaperRuns; ++i)
      run_bench("run " + sh_quote(std::string(HB_SOURCE_DIR) + "/recipes/hmr2300-paper.json") +
                " --db paper.db --serial SN-" + std::to_string(i) + " --seed " +
                std::to_string(i + 1) + " --yes --quiet --report-dir reports");
    return path;
  }();
  return db;
}

void BM_SyncPaperRuns(benchmark::State& state) {
  PgCluster& pg = PgCluster::get();
  const auto db = paper_db().string();
  int64_t samples = 0;
  for (auto _ : state) {
    state.PauseTiming();
    auto central = CentralStore::open(pg.create_database(), CentralStore::Access::write);
    state.ResumeTiming();
    const auto r = hb::db::pg::sync_database(db, central, {"bench-1", {}});
    if (r.runs != kPaperRuns) state.SkipWithError("not every run was synced");
    samples += r.samples;
  }
  state.SetItemsProcessed(samples);
  state.counters["samples_per_s"] =
      benchmark::Counter(static_cast<double>(samples), benchmark::Counter::kIsRate);
}
BENCHMARK(BM_SyncPaperRuns)->Unit(benchmark::kMillisecond)->UseRealTime()->MinTime(3.0);

// The same rows as the sync sends them, made ready before the clock starts, in one COPY.
void BM_PlainCopySamples(benchmark::State& state) {
  PgCluster& pg = PgCluster::get();
  const auto db = paper_db();
  // The rows: read through psql-free SQLite, formatted as COPY text once.
  std::string data;
  int64_t rows = 0;
  {
    sqlite3* h = nullptr;
    sqlite3_open_v2(db.c_str(), &h, SQLITE_OPEN_READONLY, nullptr);
    sqlite3_stmt* s = nullptr;
    sqlite3_prepare_v2(h,
                       "SELECT st.run_id, st.idx, s.seq, s.t_s, s.x_nT, s.y_nT, s.z_nT, s.raw_x, "
                       "s.raw_y, s.raw_z, s.valid FROM samples s JOIN steps st ON st.id = "
                       "s.step_id ORDER BY st.run_id, st.idx, s.seq",
                       -1, &s, nullptr);
    while (sqlite3_step(s) == SQLITE_ROW) {
      data += std::to_string(sqlite3_column_int64(s, 0)) + "\t2026-12-01";
      for (int c = 1; c < 11; ++c) {
        data += '\t';
        if (sqlite3_column_type(s, c) == SQLITE_NULL)
          data += "\\N";
        else
          data += reinterpret_cast<const char*>(sqlite3_column_text(s, c));
      }
      data += '\n';
      ++rows;
    }
    sqlite3_finalize(s);
    sqlite3_close(h);
  }
  int64_t copied = 0;
  for (auto _ : state) {
    state.PauseTiming();
    const std::string uri = pg.create_database();
    // The central schema and the month's partition, as the sync would find them.
    CentralStore::open(uri, CentralStore::Access::write);
    PGconn* c = PQconnectdb(uri.c_str());
    PQclear(PQexec(c,
                   "CREATE TABLE samples_y2026m12 PARTITION OF samples FOR VALUES FROM "
                   "('2026-12-01') TO ('2027-01-01')"));
    state.ResumeTiming();
    PQclear(PQexec(c, "BEGIN"));
    PQclear(PQexec(c,
                   "COPY samples (run_id, month, step_idx, seq, t_s, x_nT, y_nT, z_nT, raw_x, "
                   "raw_y, raw_z, valid) FROM STDIN"));
    constexpr std::size_t kChunk = 1 << 20;
    for (std::size_t at = 0; at < data.size(); at += kChunk)
      PQputCopyData(c, data.data() + at, static_cast<int>(std::min(kChunk, data.size() - at)));
    PQputCopyEnd(c, nullptr);
    bool ok = true;
    for (PGresult* r = PQgetResult(c); r; r = PQgetResult(c)) {
      ok = ok && PQresultStatus(r) == PGRES_COMMAND_OK;
      PQclear(r);
    }
    PGresult* commit = PQexec(c, "COMMIT");
    ok = ok && PQresultStatus(commit) == PGRES_COMMAND_OK;
    PQclear(commit);
    state.PauseTiming();
    PQfinish(c);
    state.ResumeTiming();
    if (!ok) state.SkipWithError("the COPY failed");
    copied += rows;
  }
  state.SetItemsProcessed(copied);
  state.counters["samples_per_s"] =
      benchmark::Counter(static_cast<double>(copied), benchmark::Counter::kIsRate);
}
BENCHMARK(BM_PlainCopySamples)->Unit(benchmark::kMillisecond)->UseRealTime()->MinTime(3.0);

constexpr int kStoredRuns = 10000;
// How long the one sync of the 10 000 runs took (a figure of its own: many small runs).
double g_sync_seconds = 0.0;
int64_t g_synced_samples = 0;
constexpr int kSerials = 100;

// A central store with kStoredRuns runs: one quick run made by `bench run`, cloned in its bench
// database (every row, new UUIDs, 100 serials, one minute apart), then synced. Made once.
std::string& ten_thousand_runs_uri() {
  static std::string uri = [] {
    const auto db = work_dir() / "many.db";
    run_bench("run " + sh_quote(std::string(HB_SOURCE_DIR) + "/recipes/quick.json") +
              " --db many.db --serial SN-0 --seed 7 --yes --quiet --report-dir reports");
    const std::string n = std::to_string(kStoredRuns - 1);
    sqlite_exec(db, R"sql(
BEGIN;
CREATE TEMP TABLE n AS WITH RECURSIVE k(i) AS (SELECT 1 UNION ALL SELECT i + 1 FROM k WHERE i < )sql" +
                        n + R"sql() SELECT i FROM k;
INSERT INTO runs (id, uuid, recipe_name, recipe_text, recipe_sha256, config_json, coil_model,
  coil_serial, coil_firmware, mag_model, mag_serial, mag_firmware, dut_serial, operator,
  software_version, seed, started_at, ended_at, status, reason, owner_pid, lease_until)
SELECT 1 + i, uuid || '-' || i, recipe_name, recipe_text, recipe_sha256, config_json, coil_model,
  coil_serial, coil_firmware, mag_model, mag_serial, mag_firmware, 'SN-' || (i % )sql" +
                        std::to_string(kSerials) + R"sql(), operator,
  software_version, seed, strftime('%Y-%m-%dT%H:%M:%fZ', started_at, '-' || i || ' minutes'),
  strftime('%Y-%m-%dT%H:%M:%fZ', ended_at, '-' || i || ' minutes'), status, reason, owner_pid,
  lease_until FROM runs, n WHERE runs.id = 1;
INSERT INTO steps (run_id, idx, kind, role, label, source, field_x_nT, field_y_nT, field_z_nT,
  settle_s, samples_planned, tolerance_nT, session, limit_per_axis_nT, readback_start_x_nT,
  readback_start_y_nT, readback_start_z_nT, readback_end_x_nT, readback_end_y_nT,
  readback_end_z_nT, status, started_at, ended_at, n_valid, n_invalid)
SELECT 1 + i, idx, kind, role, label, source, field_x_nT, field_y_nT, field_z_nT,
  settle_s, samples_planned, tolerance_nT, session, limit_per_axis_nT, readback_start_x_nT,
  readback_start_y_nT, readback_start_z_nT, readback_end_x_nT, readback_end_y_nT,
  readback_end_z_nT, status, started_at, ended_at, n_valid, n_invalid
  FROM steps, n WHERE steps.run_id = 1;
INSERT INTO samples (step_id, seq, t_s, x_nT, y_nT, z_nT, raw_x, raw_y, raw_z, valid)
SELECT t.id, s.seq, s.t_s, s.x_nT, s.y_nT, s.z_nT, s.raw_x, s.raw_y, s.raw_z, s.valid
  FROM samples s JOIN steps o ON o.id = s.step_id JOIN steps t ON t.idx = o.idx AND t.run_id > 1
 WHERE o.run_id = 1;
INSERT INTO fits (id, run_id, model, created_at, software_version, parameters_json, B0_x_nT,
  B0_y_nT, B0_z_nT, b_x_nT, b_y_nT, b_z_nT, cond_A)
SELECT id + 100 * i, 1 + i, model, created_at, software_version, parameters_json, B0_x_nT,
  B0_y_nT, B0_z_nT, b_x_nT, b_y_nT, b_z_nT, cond_A FROM fits, n WHERE fits.run_id = 1;
INSERT INTO validations (fit_id, run_id, model, created_at, limit_per_axis_nT, passed,
  max_axis_error_nT, mean_modulus_nT, max_modulus_nT, vectors_json)
SELECT fit_id + 100 * i, 1 + i, model, created_at, limit_per_axis_nT, passed,
  max_axis_error_nT, mean_modulus_nT, max_modulus_nT, vectors_json
  FROM validations, n WHERE validations.run_id = 1;
INSERT INTO events (run_id, at, kind, message)
SELECT 1 + i, at, kind, message FROM events, n WHERE events.run_id = 1;
COMMIT;
)sql");
    const std::string target = PgCluster::get().create_database();
    auto central = CentralStore::open(target, CentralStore::Access::write);
    const auto t0 = std::chrono::steady_clock::now();
    const auto r = hb::db::pg::sync_database(db.string(), central, {"bench-1", {}});
    g_sync_seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    g_synced_samples = r.samples;
    if (r.runs != kStoredRuns) throw std::runtime_error("the 10 000 runs were not all synced");
    return target;
  }();
  return uri;
}

void BM_ReportSerialFromCentral(benchmark::State& state) {
  auto central = CentralStore::open(ten_thousand_runs_uri(), CentralStore::Access::read);
  std::size_t history = 0;
  for (auto _ : state) {
    const auto run = central.latest_completed_run("SN-42");
    if (!run) {
      state.SkipWithError("no run of SN-42");
      break;
    }
    const auto report = hb::report::build_report(central, *run, "");
    history = report.history.size();
    benchmark::DoNotOptimize(report);
  }
  state.counters["history"] = static_cast<double>(history);
  state.counters["sync_10000_runs_s"] = g_sync_seconds;
  state.counters["sync_10000_runs_samples"] = static_cast<double>(g_synced_samples);
}
BENCHMARK(BM_ReportSerialFromCentral)->Unit(benchmark::kMillisecond)->UseRealTime();

// A sync that finds nothing new on a bench holding 10 000 runs: what every continuous sync
// costs once the backlog is in.
void BM_ResyncNothingNew(benchmark::State& state) {
  auto central = CentralStore::open(ten_thousand_runs_uri(), CentralStore::Access::write);
  for (auto _ : state) {
    const auto r =
        hb::db::pg::sync_database((work_dir() / "many.db").string(), central, {"bench-1", {}});
    if (r.present != kStoredRuns || r.runs != 0) state.SkipWithError("the store changed");
  }
}
BENCHMARK(BM_ResyncNothingNew)->Unit(benchmark::kMillisecond)->UseRealTime();

// The same report from the bench's SQLite file that was synced, for comparison.
void BM_ReportSerialFromSqlite(benchmark::State& state) {
  ten_thousand_runs_uri();
  auto store = hb::db::Store::open((work_dir() / "many.db").string());
  for (auto _ : state) {
    const auto run = store.latest_completed_run("SN-42");
    benchmark::DoNotOptimize(hb::report::build_report(store, *run, ""));
  }
}
BENCHMARK(BM_ReportSerialFromSqlite)->Unit(benchmark::kMillisecond)->UseRealTime();

// `bench report --serial SN-42 --db postgresql://…` as a person runs it: a process, a
// connection, the report, Markdown on stdout.
void BM_ReportCommandFromCentral(benchmark::State& state) {
  const std::string uri = ten_thousand_runs_uri();
  for (auto _ : state) run_bench("report --serial SN-42 --db " + sh_quote(uri));
}
BENCHMARK(BM_ReportCommandFromCentral)->Unit(benchmark::kMillisecond)->UseRealTime()->MinTime(3.0);

// The same command on the bench's SQLite file, for comparison.
void BM_ReportCommandFromSqlite(benchmark::State& state) {
  ten_thousand_runs_uri();
  for (auto _ : state) run_bench("report --serial SN-42 --db many.db");
}
BENCHMARK(BM_ReportCommandFromSqlite)->Unit(benchmark::kMillisecond)->UseRealTime()->MinTime(3.0);

}  // namespace

BENCHMARK_MAIN();
