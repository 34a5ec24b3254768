#pragma once
// Reading stored runs, whatever holds them: a bench's own SQLite file (Store) or the fleet's
// central store. Reports, exports and listings read through this, so they read the same from
// either.
#include <cstddef>
#include <cstdint>
#include <optional>
#include <string>
#include <vector>

#include "hb/db/records.hpp"

namespace hb::db {

class RunReader {
 public:
  virtual ~RunReader() = default;

  virtual std::optional<RunRecord> run(int64_t id) = 0;
  virtual std::optional<RunRecord> run_by_uuid(const std::string& uuid) = 0;
  // Newest first (by started_at, then id); every run when no `dut_serial` is given.
  virtual std::vector<RunRecord> runs(const std::optional<std::string>& dut_serial) = 0;
  // The newest by started_at of the serial's completed runs: of any purpose, or of one
  // ("calibration", "check"), or of one recipe.
  virtual std::optional<int64_t> latest_completed_run(
      const std::string& dut_serial, const std::optional<std::string>& purpose = std::nullopt,
      const std::optional<std::string>& recipe = std::nullopt) = 0;
  // Newest first, at most `limit`; narrow rows, whatever the number of runs stored.
  virtual std::vector<RunSummary> run_summaries(const std::optional<std::string>& dut_serial,
                                                std::size_t limit) = 0;
  virtual int64_t count_runs(const std::optional<std::string>& dut_serial) = 0;
  // The serial's completed calibrations fitted with `model`, newest first, at most `limit`.
  virtual std::vector<HistoryRecord> history(const std::string& dut_serial,
                                             const std::string& model, std::size_t limit) = 0;
  virtual std::optional<CertificateRecord> certificate(int64_t run_id) = 0;
  // The steps of the run's certificates' lives, in order; none for a store that keeps none.
  virtual std::vector<CertificateLogRecord> certificate_log(int64_t /*run_id*/) { return {}; }
  virtual std::vector<StepRecord> steps(int64_t run_id) = 0;               // by idx
  virtual std::vector<SampleRecord> samples(int64_t run_id, int idx) = 0;  // by seq
  virtual int64_t count_samples(int64_t run_id, bool valid_only) = 0;
  virtual std::vector<EventRecord> events(int64_t run_id) = 0;  // in insertion order
  // "Latest" is the most recently added row.
  virtual std::optional<FitRecord> latest_fit(int64_t run_id, const std::string& model) = 0;
  virtual std::vector<FitRecord> fits(int64_t run_id) = 0;  // in insertion order
  virtual std::optional<ValidationRecord> latest_validation(int64_t run_id,
                                                            const std::string& model) = 0;
  // Every validation of a run, in insertion order.
  virtual std::vector<ValidationRecord> validations(int64_t run_id) = 0;
};

}  // namespace hb::db
