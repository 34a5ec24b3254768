#pragma once
// What the fleet tests share: a fresh central database per test on the process's cluster,
// simulated benches made by the real `bench` program, and counts on both sides.
#include <sqlite3.h>

#include <map>
#include <string>

#include "e2e_support.hpp"
#include "hb/db/store.hpp"
#include "pg_cluster.hpp"

namespace hb::fleet_test {

using e2e::quote;

// The tables a run is made of, as both stores name them.
inline const char* const kRunTables[] = {"runs",        "steps",  "samples",     "fits",
                                         "validations", "events", "certificates"};

inline long long sqlite_count(const std::filesystem::path& db, const std::string& sql) {
  sqlite3* h = nullptr;
  if (sqlite3_open_v2(db.c_str(), &h, SQLITE_OPEN_READONLY, nullptr) != SQLITE_OK)
    throw std::runtime_error("cannot open " + db.string());
  sqlite3_busy_timeout(h, 5000);  // a bench process may be writing
  sqlite3_stmt* st = nullptr;
  if (sqlite3_prepare_v2(h, sql.c_str(), -1, &st, nullptr) != SQLITE_OK) {
    const std::string why = sqlite3_errmsg(h);
    sqlite3_close(h);
    throw std::runtime_error(sql + ": " + why);
  }
  long long v = -1;
  if (sqlite3_step(st) == SQLITE_ROW) v = sqlite3_column_int64(st, 0);
  sqlite3_finalize(st);
  sqlite3_close(h);
  return v;
}

inline void sqlite_exec(const std::filesystem::path& db, const std::string& sql) {
  sqlite3* h = nullptr;
  sqlite3_open(db.c_str(), &h);
  char* err = nullptr;
  const int rc = sqlite3_exec(h, sql.c_str(), nullptr, nullptr, &err);
  const std::string why = err ? err : "";
  sqlite3_free(err);
  sqlite3_close(h);
  if (rc != SQLITE_OK) throw std::runtime_error(sql + ": " + why);
}

class FleetTest : public e2e::BenchTest {
 protected:
  void SetUp() override {
    BenchTest::SetUp();
    try {
      uri_ = PgCluster::get().create_database();
      db_ = PgCluster::db_of(uri_);
    } catch (const std::exception& e) {
      GTEST_FAIL() << e.what();
    }
  }

  PgCluster& pg() { return PgCluster::get(); }
  std::string pg_text(const std::string& sql) { return pg().exec(db_, sql); }
  long long pg_count(const std::string& sql) { return pg().count(db_, sql); }

  // A bench configuration naming its station (empty: the database generates one).
  std::string station_config(const std::string& name, const std::string& id,
                             const std::string& extra = "") {
    const std::string file = name + ".json";
    e2e::spit(dir_ / file, "{" + (id.empty() ? "" : "\"station\": {\"id\": \"" + id + "\"}") +
                               (extra.empty() || id.empty() ? "" : ", ") + extra + "}");
    return file;
  }

  // quick.json as a calibration, which earns a certificate when it completes (quick.json
  // itself is a check): written into the test's folder; its absolute path.
  std::string quick_calibration() {
    std::string text = e2e::slurp(repo("recipes/quick.json"));
    text.replace(text.find("\"purpose\": \"check\""), 18, "\"purpose\": \"calibration\"");
    text.replace(text.find("\"recipe\": \"quick\""), 17, "\"recipe\": \"quick-cal\"");
    e2e::spit(dir_ / "quick-cal.json", text);
    return (dir_ / "quick-cal.json").string();
  }

  // One simulated run on the bench whose database is `db` (quick.json: a check run).
  e2e::Result calibrate(const std::string& db, const std::string& serial, int seed,
                        const std::string& config = "",
                        const std::string& recipe = "recipes/quick.json",
                        const std::string& extra = "") {
    const std::string path = recipe.front() == '/' ? recipe : repo(recipe);
    return bench("run " + quote(path) + " --db " + db + " --serial " + serial + " --seed " +
                 std::to_string(seed) + " --yes --quiet --report-dir reports" +
                 (config.empty() ? "" : " --config " + config) + " " + extra);
  }

  e2e::Result sync(const std::string& db, const std::string& extra = "") {
    return bench("sync --to " + quote(uri_) + " --db " + db + " " + extra);
  }

  // Rows per table in one bench database.
  std::map<std::string, long long> local_counts(const std::string& db) {
    std::map<std::string, long long> out;
    for (const char* t : kRunTables)
      out[t] = sqlite_count(dir_ / db, std::string("SELECT count(*) FROM ") + t);
    return out;
  }
  std::map<std::string, long long> central_counts() {
    std::map<std::string, long long> out;
    for (const char* t : kRunTables) out[t] = pg_count(std::string("SELECT count(*) FROM ") + t);
    return out;
  }

  // Every central row of every table, so "nothing changed" can be compared whole.
  std::string central_dump() {
    std::string out;
    for (const char* t : {"stations", "runs", "steps", "fits", "validations", "events",
                          "certificates", "run_digests"})
      out += pg_text(std::string("SELECT md5(coalesce(string_agg(x::text, ',' ORDER BY x::text), "
                                 "'')) FROM ") +
                     t + " x") +
             "\n";
    out += pg_text("SELECT count(*), sum(raw_x), sum(t_s), min(ctid::text) FROM samples") + "\n";
    return out;
  }

  // A run whose process "died" mid-way: stored running without a lease, with one step's
  // samples, so the next bench command finds it interrupted.
  void add_dead_run(const std::string& db, const std::string& serial) {
    db::Store store = db::Store::open((dir_ / db).string());
    db::RunRecord r;
    r.uuid = "dead0000-0000-4000-8000-" + std::to_string(100000000000 + std::rand() % 1000000);
    r.recipe_name = "quick";
    r.recipe_text = "{}";
    r.recipe_sha256 = "0";
    r.config_json = "{}";
    r.coil_model = "sim";
    r.coil_serial = "C1";
    r.coil_firmware = "1";
    r.mag_model = "HMR2300R";
    r.mag_serial = serial;
    r.mag_firmware = "1";
    r.dut_serial = serial;
    r.software_version = "test";
    r.started_at = "2026-11-30T23:59:59.000Z";
    r.owner_pid = 999999;
    const int64_t id = store.create_run(r);
    db::StepRecord s;
    s.idx = 0;
    s.kind = "dwell";
    s.role = "zero_field";
    s.label = "zero";
    s.source = "steps[0]";
    s.samples_planned = 10;
    store.insert_planned_steps(id, {s});
    store.start_step(id, 0, db::Vec3{0.5, -0.25, 1e-7}, "2026-11-30T23:59:59.500Z");
    std::vector<db::SampleRecord> samples;
    for (int i = 0; i < 4; ++i)
      samples.push_back({i, 0.1 * i, {1.0 / 3, -2.5e-9, 1e300}, {1, -2, 3}, i != 0});
    store.append_samples(id, 0, samples);
  }

  std::string uri_;
  std::string db_;
};

}  // namespace hb::fleet_test
