#pragma once
// The run store: one SQLite file holding runs, their planned steps, every sample, fits,
// validations and the run log (docs/storage.md). Rows map one to one to the
// structs below, so what the bench writes is what a plain `sqlite3` query reads.
//
// Times are ISO 8601 UTC text supplied by the caller (the store never reads a clock).
// Status, kind and role are the lower-case words of the schema's CHECK constraints; any
// other word is refused with a DbError. SQLite cannot store NaN: a NaN reading is stored as
// NULL and read back as NaN.
#include <array>
#include <cstdint>
#include <memory>
#include <optional>
#include <stdexcept>
#include <string>
#include <vector>

#include "hb/db/lease.hpp"

namespace hb::db {

using Vec3 = std::array<double, 3>;

// The one error kind of db/: which store operation failed and SQLite's (or our) reason.
class DbError : public std::runtime_error {
 public:
  // `code` is SQLite's extended result code, or 0 when the store itself refused.
  DbError(std::string operation, std::string detail, int code = 0);
  const std::string& operation() const { return operation_; }
  const std::string& detail() const { return detail_; }
  int code() const { return code_; }

 private:
  std::string operation_;
  std::string detail_;
  int code_;
};

struct RunRecord {
  int64_t id = 0;  // assigned by create_run
  std::string uuid;
  std::string recipe_name;
  std::string recipe_text;
  std::string recipe_sha256;
  std::string config_json;
  std::string coil_model;
  std::string coil_serial;
  std::string coil_firmware;
  std::string mag_model;
  std::string mag_serial;
  std::string mag_firmware;
  std::string dut_serial;
  std::string operator_name;  // column `operator`
  std::string software_version;
  // Stored as the signed 64-bit integer with the same bits: SQLite integers are signed.
  std::optional<uint64_t> seed;
  std::string started_at;
  std::optional<std::string> ended_at;
  std::string status = "running";  // running | completed | failed | aborted | interrupted
  std::optional<std::string> reason;
  std::optional<int64_t> owner_pid;  // the process that ran it last (for messages)
  // Unused by this code: liveness is the run's lease (lease.hpp), not a time.
  std::optional<std::string> lease_until;
};

struct StepRecord {
  int64_t id = 0;              // assigned by insert_planned_steps
  int64_t run_id = 0;          // assigned by insert_planned_steps
  int idx = 0;                 // position in the plan, from 0
  std::string kind = "dwell";  // dwell | power_cycle | prompt | wait
  std::string role = "none";   // none | zero_field | fit | check | validation
  std::string label;
  std::string source;
  Vec3 field_nT{};
  double settle_s = 0.0;
  int64_t samples_planned = 0;
  double tolerance_nT = 0.0;
  std::optional<int64_t> session;
  // The power session the step ran in (schema version 2; none in a version-1 file).
  std::optional<int64_t> power_session;
  std::optional<double> limit_per_axis_nT;
  std::optional<Vec3> readback_start_nT;
  std::optional<Vec3> readback_end_nT;
  std::string status = "pending";  // pending | running | completed | failed | skipped
  std::optional<std::string> started_at;
  std::optional<std::string> ended_at;
  int64_t n_valid = 0;  // counted from the stored samples when the step ends
  int64_t n_invalid = 0;
};

struct SampleRecord {
  int64_t seq = 0;  // order within the step
  double t_s = 0.0;
  Vec3 field_nT{};
  std::array<int32_t, 3> raw{};
  bool valid = true;
};

struct EventRecord {
  int64_t id = 0;
  int64_t run_id = 0;
  std::string at;
  std::string kind;  // free word: resumed, aborted, warning, step_failed, ...
  std::string message;
};

struct FitRecord {
  int64_t id = 0;  // assigned by add_fit
  int64_t run_id = 0;
  std::string model;
  std::string created_at;
  std::string software_version;
  std::string parameters_json;  // the full fit result, as the caller serialised it
  Vec3 B0_nT{};
  std::optional<Vec3> b_nT;  // absent for models without the b term
  std::optional<double> cond_A;
};

struct ValidationRecord {
  int64_t id = 0;  // assigned by add_validation
  int64_t fit_id = 0;
  int64_t run_id = 0;  // must be the fit's run
  std::string model;   // must be the fit's model
  std::string created_at;
  double limit_per_axis_nT = 0.0;
  bool passed = false;
  double max_axis_error_nT = 0.0;
  double mean_modulus_nT = 0.0;
  double max_modulus_nT = 0.0;
  std::string vectors_json;
};

// One connection to one file. Not thread-safe: use one Store per thread or process; other
// connections (a technician's `sqlite3`) may read and write the same file concurrently.
// Every writing call is one transaction: it applies fully or, on a DbError, not at all.
class Store {
 public:
  // The schema version this code writes; files at a higher version are refused.
  static int latest_schema_version();

  // Opens or creates the file, sets WAL, foreign keys, synchronous=NORMAL and a 5 s busy
  // timeout, and applies pending migrations in one transaction.
  static Store open(const std::string& path);

  // A moved-from Store may only be assigned to or destroyed.
  Store(Store&&) noexcept;
  Store& operator=(Store&&) noexcept;
  Store(const Store&) = delete;
  Store& operator=(const Store&) = delete;
  ~Store();

  int schema_version();

  // Runs. Stored as running: `run.id`, status, ended_at and reason are ignored. A run made
  // this way has no lease: interrupt_dead_runs() takes it for abandoned (tests, imports).
  int64_t create_run(const RunRecord& run);

  // --- Liveness of running runs (lease.hpp). A run's owner holds its lease from before the
  // row reads `running` until after it no longer does, so a running run whose lease anyone
  // can take (or whose lease file is gone) has no live owner. ---
  struct StartedRun {
    int64_t id = 0;
    RunLease lease;  // release_and_remove() it once the run has finished
  };
  // Takes the lease of `run.uuid` (`<db>.run-<uuid>.lock`), then stores the run as running
  // with its planned steps in one transaction: a run row never exists without its steps.
  StartedRun start_run(const RunRecord& run, const std::vector<StepRecord>& steps);
  // Every running run without a live owner becomes interrupted, with the reason
  // "process died (pid N)" and an `interrupted` event; returns them as they now read.
  std::vector<RunRecord> interrupt_dead_runs(const std::string& at);
  // interrupted -> running, for `bench resume`, in one transaction: takes the lease, stores
  // `owner_pid`, clears the end, resets every step from `redo_from` on that is not pending
  // (deleting its samples) and logs a `resumed` event with `message`. DbError when the run
  // is not interrupted.
  RunLease resume_run(int64_t run_id, int64_t owner_pid, int redo_from, const std::string& message,
                      const std::string& at);
  // The lease file of the run with this uuid, beside the database file.
  std::string lease_file(const std::string& uuid) const;
  // Any end status but running; an empty `reason` is stored as NULL.
  void finish_run(int64_t run_id, const std::string& status, const std::string& reason,
                  const std::string& ended_at);
  void add_event(int64_t run_id, const std::string& kind, const std::string& message,
                 const std::string& at);

  // Steps. The planned steps are stored pending, their id/run_id/status fields ignored.
  void insert_planned_steps(int64_t run_id, const std::vector<StepRecord>& steps);
  // pending -> running.
  void start_step(int64_t run_id, int idx, std::optional<Vec3> readback_start_nT,
                  const std::string& at);
  // Only for a running step.
  void append_samples(int64_t run_id, int idx, const std::vector<SampleRecord>& samples);
  // running -> completed, storing `last_samples` in the same transaction.
  void complete_step(int64_t run_id, int idx, const std::vector<SampleRecord>& last_samples,
                     std::optional<Vec3> readback_end_nT, const std::string& at);
  // pending or running -> failed, keeping the samples stored so far; logs `reason` as a
  // step_failed event in the same transaction.
  void fail_step(int64_t run_id, int idx, const std::string& reason, const std::string& at);
  // Any status -> pending, deleting the step's samples, so a resume can redo it.
  void reset_step(int64_t run_id, int idx);

  // Fits and validations: every call adds a row; nothing is overwritten.
  int64_t add_fit(const FitRecord& fit);
  int64_t add_validation(const ValidationRecord& validation);

  std::optional<RunRecord> run(int64_t id);
  std::optional<RunRecord> run_by_uuid(const std::string& uuid);
  // Newest first (by started_at, then id); every run when no `dut_serial` is given.
  std::vector<RunRecord> runs(const std::optional<std::string>& dut_serial = std::nullopt);
  // The newest by started_at of the serial's completed runs.
  std::optional<int64_t> latest_completed_run(const std::string& dut_serial);
  std::vector<StepRecord> steps(int64_t run_id);               // by idx
  std::vector<SampleRecord> samples(int64_t run_id, int idx);  // by seq
  int64_t count_samples(int64_t run_id, bool valid_only);
  std::vector<EventRecord> events(int64_t run_id);  // in insertion order
  // "Latest" is the most recently added row.
  std::optional<FitRecord> latest_fit(int64_t run_id, const std::string& model);
  std::vector<FitRecord> fits(int64_t run_id);  // in insertion order
  std::optional<ValidationRecord> latest_validation(int64_t run_id, const std::string& model);

  // SQLite's `PRAGMA integrity_check` plus `foreign_key_check`; "ok" when both are clean.
  std::string integrity_check();

 private:
  struct Impl;
  explicit Store(std::unique_ptr<Impl> impl);
  std::unique_ptr<Impl> impl_;
};

}  // namespace hb::db
