#pragma once
// The life of a run's certificates, read from the store: which numbers the run was given, in
// order, and what each one is now. A certificate is a draft until a named person approves
// it, issued from then on, and superseded once an amended certificate replaces it; the
// store only appends the steps (db::CertificateLogRecord), this reads the status from them.
#include <cstdint>
#include <optional>
#include <string>
#include <vector>

#include "hb/db/reader.hpp"

namespace hb::report {

enum class CertificateStatus { draft, issued, superseded };
const char* to_string(CertificateStatus s);  // "draft", "issued", "superseded"

struct CertificateState {
  std::string number;
  CertificateStatus status = CertificateStatus::issued;
  std::string numbered_at;            // when the number was given
  std::string issued_at;              // ISO 8601; empty for a draft
  std::string approved_by;            // empty when nobody approved it (no approval step)
  std::optional<std::string> amends;  // the number it replaces
  std::string amend_reason;
  std::optional<std::string> superseded_by;
  // What it certifies: the run's fits up to this one; none: the run's latest (a draft, or a
  // certificate issued before its fits were recorded with it).
  std::optional<int64_t> fit_id;
  int amendment = 0;  // its place in the chain: 0 for the first number
};

// Oldest first; the last is the run's current certificate. Empty for a run without one.
std::vector<CertificateState> certificate_chain(db::RunReader& store, int64_t run_id);

// One line for a listing: "CAGE2-…-000017, issued 2026-12-18, approved by A. Metrologist",
// "…, draft: awaiting approval", "…, superseded by …", "…, amends …: reason".
std::string certificate_line(const CertificateState& c);

}  // namespace hb::report
