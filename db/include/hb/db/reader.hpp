#pragma once
// Reading stored runs, whatever holds them: a bench's own SQLite file (Store) or the fleet's
// central store. Reports, exports and listings read through this, so they read the same from
// either.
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
  // The newest by started_at of the serial's completed runs.
  virtual std::optional<int64_t> latest_completed_run(const std::string& dut_serial) = 0;
  virtual std::vector<StepRecord> steps(int64_t run_id) = 0;               // by idx
  virtual std::vector<SampleRecord> samples(int64_t run_id, int idx) = 0;  // by seq
  virtual int64_t count_samples(int64_t run_id, bool valid_only) = 0;
  virtual std::vector<EventRecord> events(int64_t run_id) = 0;  // in insertion order
  // "Latest" is the most recently added row.
  virtual std::optional<FitRecord> latest_fit(int64_t run_id, const std::string& model) = 0;
  virtual std::vector<FitRecord> fits(int64_t run_id) = 0;  // in insertion order
  virtual std::optional<ValidationRecord> latest_validation(int64_t run_id,
                                                            const std::string& model) = 0;
};

}  // namespace hb::db
