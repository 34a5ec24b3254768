#pragma once
// The run store: one SQLite file holding runs, their planned steps, every sample, fits,
// validations and the run log (docs/storage.md), as the records of records.hpp. A status,
// kind or role that is not a word of the schema's CHECK constraints is refused with a
// DbError.
#include <array>
#include <cstdint>
#include <memory>
#include <optional>
#include <stdexcept>
#include <string>
#include <vector>

#include "hb/db/coil_records.hpp"
#include "hb/db/lease.hpp"
#include "hb/db/reader.hpp"
#include "hb/db/records.hpp"

namespace hb::db {

// One connection to one file. Not thread-safe: use one Store per thread or process; other
// connections (a technician's `sqlite3`) may read and write the same file concurrently.
// Every writing call is one transaction: it applies fully or, on a DbError, not at all.
class Store final : public RunReader {
 public:
  // The schema version this code writes; files at a higher version are refused.
  static int latest_schema_version();

  // Opens or creates the file, sets WAL, foreign keys, synchronous=NORMAL and a 5 s busy
  // timeout, and applies pending migrations in one transaction.
  static Store open(const std::string& path);
  // Opens an existing, up-to-date file for reading only, writing nothing beside it either: the
  // WAL index is kept in this process's memory instead of the -shm file, so a database on a
  // full disk can still be read. Meanwhile no other process may write to the file (it waits
  // for the 5 s busy timeout, then fails), so it is for short reads of a disk without room.
  static Store open_read_only(const std::string& path);

  // A moved-from Store may only be assigned to or destroyed.
  Store(Store&&) noexcept;
  Store& operator=(Store&&) noexcept;
  Store(const Store&) = delete;
  Store& operator=(const Store&) = delete;
  ~Store() override;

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
  void finish_run(int64_t run_id, RunStatus status, const std::string& reason,
                  const std::string& ended_at);
  void add_event(int64_t run_id, EventKind kind, const std::string& message, const std::string& at,
                 std::optional<double> value = std::nullopt);

  // Steps. The planned steps are stored pending, their id/run_id/status fields ignored.
  void insert_planned_steps(int64_t run_id, const std::vector<StepRecord>& steps);
  // pending -> running.
  void start_step(int64_t run_id, int idx, std::optional<Vec3> readback_start_nT,
                  const std::string& at);
  // Only for a running step.
  void append_samples(int64_t run_id, int idx, const std::vector<SampleRecord>& samples);
  // The temperature of the running or completed dwell `t.idx` (a dwell redone after a resume
  // replaces the one before), and every dwell's of a run, in plan order.
  void record_step_temperature(int64_t run_id, const StepTemperatureRecord& t);
  std::vector<StepTemperatureRecord> step_temperatures(int64_t run_id);
  // running -> completed, storing `last_samples` in the same transaction.
  void complete_step(int64_t run_id, int idx, const std::vector<SampleRecord>& last_samples,
                     std::optional<Vec3> readback_end_nT, const std::string& at);
  // pending or running -> failed, keeping the samples stored so far; logs `reason` as a
  // step_failed event in the same transaction.
  void fail_step(int64_t run_id, int idx, const std::string& reason, const std::string& at);
  // Any status -> pending, deleting the step's samples, so a resume can redo it.
  void reset_step(int64_t run_id, int idx);

  // The typed inputs of a run's analysis, stored when it starts (replacing any earlier ones),
  // and read back; none for a run recorded before they were stored.
  void set_analysis_inputs(const AnalysisInputsRecord& inputs);
  std::optional<AnalysisInputsRecord> analysis_inputs(int64_t run_id);

  // The run's certificate: the one it has, or a new one numbered `prefix` + the next number of
  // `series` (zero-padded to 6 digits), in one transaction. A number is never given twice:
  // each series counts on from its last number even when certificates are deleted.
  CertificateRecord issue_certificate(int64_t run_id, const std::string& prefix,
                                      CertificateSeries series, const std::string& issued_at);
  // A further number of `series` for the run (an amended certificate), `prefix` + the next
  // number, logged with `entry` (its number is filled in) in one transaction.
  CertificateLogRecord amend_certificate(const std::string& prefix, CertificateSeries series,
                                         CertificateLogRecord entry);
  // Appends one step of a certificate's life; returns its id.
  int64_t log_certificate(const CertificateLogRecord& entry);
  std::vector<CertificateLogRecord> certificate_log(int64_t run_id) override;
  // The file's book: six hex digits drawn once, when the file got schema version 6, which
  // a configured station's certificate numbers carry so that two files never share one.
  std::string book();

  // Fits and validations: every call adds a row; nothing is overwritten.
  int64_t add_fit(const FitRecord& fit);
  int64_t add_validation(const ValidationRecord& validation);

  std::optional<RunRecord> run(int64_t id) override;
  std::optional<RunRecord> run_by_uuid(const std::string& uuid) override;
  // Newest first (by started_at, then id); every run when no `dut_serial` is given.
  std::vector<RunRecord> runs(const std::optional<std::string>& dut_serial = std::nullopt) override;
  // The newest by started_at of the serial's completed runs.
  std::optional<int64_t> latest_completed_run(
      const std::string& dut_serial, const std::optional<std::string>& purpose = std::nullopt,
      const std::optional<std::string>& recipe = std::nullopt) override;
  std::vector<RunSummary> run_summaries(const std::optional<std::string>& dut_serial,
                                        std::size_t limit) override;
  int64_t count_runs(const std::optional<std::string>& dut_serial) override;
  std::vector<HistoryRecord> history(const std::string& dut_serial, const std::string& model,
                                     std::size_t limit) override;
  std::optional<CertificateRecord> certificate(int64_t run_id) override;
  std::vector<StepRecord> steps(int64_t run_id) override;               // by idx
  std::vector<SampleRecord> samples(int64_t run_id, int idx) override;  // by seq
  int64_t count_samples(int64_t run_id, bool valid_only) override;
  std::vector<EventRecord> events(int64_t run_id) override;  // in insertion order
  // "Latest" is the most recently added row.
  std::optional<FitRecord> latest_fit(int64_t run_id, const std::string& model) override;
  std::vector<FitRecord> fits(int64_t run_id) override;  // in insertion order
  std::optional<ValidationRecord> latest_validation(int64_t run_id,
                                                    const std::string& model) override;

  // Every validation of a run, in insertion order (what a copy of the run needs; a report
  // reads only the latest).
  std::vector<ValidationRecord> validations(int64_t run_id) override;

  // The bench's station id (docs/fleet.md): generated once when the file was created, or the
  // one set_station_id stored. Every run of this file reports it.
  std::string station_id();
  // Adopts a configured id (a non-empty plain name); one transaction.
  void set_station_id(const std::string& id);

  // A batch: the writing calls from begin_batch() to end_batch() share one transaction
  // instead of one each, for a run on the virtual clock, which nobody watches as it happens
  // and which stores thousands of samples in a fraction of a second. Each call still applies
  // fully or not at all (a savepoint inside the batch); a crash loses the whole batch, never a
  // part of a call. Other connections see the batch's writes at end_batch(), which commits.
  // DbError when a batch or another transaction is already open.
  void begin_batch();
  // Commits the batch; nothing when none is open (also after a failure that rolled it back).
  void end_batch();
  bool in_batch() const;

  // A supply cage's coil-system calibration (schema 8, store_coils.cpp): its sweep's levels,
  // its document (once per run), and the standards a run rests on.
  void add_coil_points(int64_t run_id, const std::vector<CoilPointRecord>& points);
  std::vector<CoilPointRecord> coil_points(int64_t run_id);
  void set_coil_calibration(const CoilCalibrationRecord& calibration);
  std::optional<CoilCalibrationRecord> coil_calibration(const std::string& number);
  std::optional<CoilCalibrationRecord> coil_calibration_of_run(int64_t run_id);
  void set_run_traceability(const RunTraceabilityRecord& t);
  std::optional<RunTraceabilityRecord> run_traceability(int64_t run_id);
  // Every run with a certificate that rests on `number`, a coil calibration or a reference
  // certificate, directly or through a coil calibration made with it; by certificate number.
  std::vector<TracedCertificate> trace(const std::string& number);

  // SQLite's `PRAGMA integrity_check` plus `foreign_key_check`; "ok" when both are clean.
  std::string integrity_check();

 private:
  struct Impl;
  explicit Store(std::unique_ptr<Impl> impl);
  std::unique_ptr<Impl> impl_;
};

}  // namespace hb::db
