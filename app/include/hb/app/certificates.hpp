#pragma once
// A certificate's life in the application (docs/quality.md): numbered when a calibration
// completes, issued at once or kept as a draft until a named approver issues it, and replaced
// by an amended certificate rather than rewritten. Refusals are common::InputError.
#include <cstdint>
#include <optional>
#include <string>

#include "hb/db/store.hpp"

namespace hb::app {

struct CertificateChange {
  int64_t run_id = 0;
  std::string number;
  std::string status;                   // "draft" or "issued"
  std::optional<std::string> replaces;  // an amendment: the number it supersedes once issued
};

// A completed calibration's certificate: its number, then issued at once, or a draft when the
// run's station says `approval: required`. Once per run: a run that has one keeps it.
void certify_run(db::Store& store, int64_t run_id, const std::string& at);

// Issues the run's draft certificate, approved by `by` at `at` (its date of issue).
CertificateChange approve_certificate(db::Store& store, int64_t run_id, const std::string& by,
                                      const std::string& at);

// approve_certificate on the database at `db_path`, then the issued certificate's reports in
// `report_dir` (none when empty): what a front end without a store of its own calls.
CertificateChange approve_in_database(const std::string& db_path, int64_t run_id,
                                      const std::string& by, const std::string& report_dir);

// Whether a re-analysis of the run may go ahead: an issued certificate is never changed
// under its number, so without an amendment reason it is refused; with one, only an issued
// certificate can be amended.
void check_reanalysis(db::Store& store, int64_t run_id,
                      const std::optional<std::string>& amend_reason);

// After a re-analysis: a new number that replaces the run's issued certificate for `reason`;
// issued at once (the old one superseded), or a draft when the station requires approval.
CertificateChange amend_certificate(db::Store& store, int64_t run_id, const std::string& reason,
                                    const std::string& by, const std::string& at);

}  // namespace hb::app
