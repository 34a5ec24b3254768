#include "hb/report/certificates.hpp"

#include <algorithm>

namespace hb::report {

const char* to_string(CertificateStatus s) {
  switch (s) {
    case CertificateStatus::draft:
      return "draft";
    case CertificateStatus::issued:
      return "issued";
    case CertificateStatus::superseded:
      return "superseded";
  }
  return "issued";
}

std::string certificate_line(const CertificateState& c) {
  std::string line = c.number;
  if (c.status == CertificateStatus::draft)
    line += ", draft: awaiting approval";
  else
    line += ", issued " + c.issued_at.substr(0, 10);
  if (!c.approved_by.empty()) line += ", approved by " + c.approved_by;
  if (c.amends)
    line += ", amends " + *c.amends + (c.amend_reason.empty() ? "" : ": " + c.amend_reason);
  if (c.superseded_by) line += ", superseded by " + *c.superseded_by;
  return line;
}

std::vector<CertificateState> certificate_chain(db::RunReader& store, int64_t run_id) {
  const auto first = store.certificate(run_id);
  if (!first) return {};
  std::vector<CertificateState> chain;
  auto find = [&chain](const std::string& number) {
    return std::find_if(chain.begin(), chain.end(),
                        [&](const CertificateState& c) { return c.number == number; });
  };
  // Without a step logged, the first number was issued when it was given.
  CertificateState base;
  base.number = first->number;
  base.numbered_at = first->issued_at;
  base.issued_at = first->issued_at;
  chain.push_back(base);
  bool base_logged = false;
  for (const auto& e : store.certificate_log(run_id)) {
    auto it = find(e.number);
    if (it == chain.end()) {
      CertificateState c;
      c.number = e.number;
      c.numbered_at = e.at;
      c.amendment = static_cast<int>(chain.size());
      chain.push_back(c);
      it = std::prev(chain.end());
    } else if (it == chain.begin() && !base_logged) {
      it->issued_at.clear();
    }
    if (it == chain.begin()) base_logged = true;
    if (e.amends) {
      it->amends = e.amends;
      it->amend_reason = e.reason;
    }
    if (e.fit_id) it->fit_id = e.fit_id;
    if (e.action == "draft") {
      if (it->issued_at.empty()) it->status = CertificateStatus::draft;
    } else {
      it->status = CertificateStatus::issued;
      it->issued_at = e.at;
      it->approved_by = e.person;
    }
  }
  // An issued amendment supersedes the certificate it replaces.
  for (const auto& c : chain) {
    if (c.status == CertificateStatus::draft || !c.amends) continue;
    const auto old = find(*c.amends);
    if (old == chain.end()) continue;
    old->status = CertificateStatus::superseded;
    old->superseded_by = c.number;
  }
  return chain;
}

}  // namespace hb::report
