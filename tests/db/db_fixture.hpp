#pragma once
// Shared by the db tests: a real file in a fresh temporary folder, a second raw sqlite3
// connection to look at it the way a technician would, and plain records to store.
#include <gtest/gtest.h>
#include <sqlite3.h>

#include <cstdlib>
#include <filesystem>
#include <string>
#include <vector>

#include "hb/db/store.hpp"

namespace hb::db::test {

class TempDir {
 public:
  TempDir() {
    std::string pattern = (std::filesystem::temp_directory_path() / "hb_db_XXXXXX").string();
    if (mkdtemp(pattern.data()) == nullptr) throw std::runtime_error("mkdtemp failed");
    path_ = pattern;
  }
  TempDir(const TempDir&) = delete;
  TempDir& operator=(const TempDir&) = delete;
  ~TempDir() {
    std::error_code ec;
    std::filesystem::remove_all(path_, ec);
  }
  std::string file(const std::string& name) const { return (path_ / name).string(); }

 private:
  std::filesystem::path path_;
};

// A plain sqlite3 connection, as `sqlite3 bench.db` would open it.
class RawDb {
 public:
  explicit RawDb(const std::string& path, bool create = false) {
    const int flags = SQLITE_OPEN_READWRITE | (create ? SQLITE_OPEN_CREATE : 0);
    if (sqlite3_open_v2(path.c_str(), &db_, flags, nullptr) != SQLITE_OK) {
      throw std::runtime_error("cannot open " + path);
    }
  }
  RawDb(const RawDb&) = delete;
  RawDb& operator=(const RawDb&) = delete;
  ~RawDb() { sqlite3_close_v2(db_); }
  sqlite3* get() const { return db_; }

  // Returns the result code, so a test can expect a failure.
  int exec(const std::string& sql) {
    return sqlite3_exec(db_, sql.c_str(), nullptr, nullptr, nullptr);
  }

  // One column of the first row as text; "<none>" when there is no row.
  std::string text(const std::string& sql, int column = 0) {
    sqlite3_stmt* s = nullptr;
    if (sqlite3_prepare_v2(db_, sql.c_str(), -1, &s, nullptr) != SQLITE_OK) {
      throw std::runtime_error(std::string("prepare: ") + sqlite3_errmsg(db_));
    }
    std::string out = "<none>";
    const int rc = sqlite3_step(s);
    if (rc == SQLITE_ROW) {
      const auto* p = sqlite3_column_text(s, column);
      out = p != nullptr ? reinterpret_cast<const char*>(p) : "<null>";
    } else if (rc != SQLITE_DONE) {
      sqlite3_finalize(s);
      throw std::runtime_error(std::string("step: ") + sqlite3_errmsg(db_));
    }
    sqlite3_finalize(s);
    return out;
  }
  int64_t integer(const std::string& sql) { return std::stoll(text(sql)); }

 private:
  sqlite3* db_ = nullptr;
};

inline RunRecord make_run(const std::string& uuid, const std::string& dut_serial,
                          const std::string& started_at) {
  RunRecord r;
  r.uuid = uuid;
  r.recipe_name = "hmr2300-paper";
  r.recipe_text = R"({"name": "hmr2300-paper", "steps": []})";
  r.recipe_sha256 = "9f86d081884c7d659a2feaa0c55ad015a3bf4f1b2b0b822cd15d6c15b0f00a08";
  r.config_json = R"({"coil": "sim", "magnetometer": "sim"})";
  r.coil_model = "HC-3";
  r.coil_serial = "C-0042";
  r.coil_firmware = "2.1";
  r.mag_model = "HMR2300R";
  r.mag_serial = dut_serial;
  r.mag_firmware = "1.0";
  r.dut_serial = dut_serial;
  r.operator_name = "tech";
  r.software_version = "0.1.0";
  r.seed = 7;
  r.started_at = started_at;
  r.owner_pid = 4242;
  r.lease_until = "2024-05-01T10:00:30Z";
  return r;
}

inline StepRecord make_dwell(int idx, double x_nT, int64_t samples) {
  StepRecord s;
  s.idx = idx;
  s.kind = "dwell";
  s.role = "fit";
  s.label = "x = " + std::to_string(x_nT) + " nT";
  s.source = "steps[1]";
  s.field_nT = {x_nT, 0.0, 0.0};
  s.settle_s = 2.0;
  s.samples_planned = samples;
  s.tolerance_nT = 50.0;
  return s;
}

// `n` samples with sequence numbers from `first`; every `invalid_every`-th one invalid.
inline std::vector<SampleRecord> make_samples(int64_t first, int64_t n, int64_t invalid_every = 0) {
  std::vector<SampleRecord> out;
  for (int64_t seq = first; seq < first + n; ++seq) {
    SampleRecord s;
    s.seq = seq;
    s.t_s = 0.1 * static_cast<double>(seq);
    s.field_nT = {1500.0 + static_cast<double>(seq), -20.5, 48000.25};
    s.raw = {static_cast<int32_t>(seq), -3, 72000};
    s.valid = invalid_every == 0 || seq % invalid_every != 0;
    out.push_back(s);
  }
  return out;
}

}  // namespace hb::db::test
