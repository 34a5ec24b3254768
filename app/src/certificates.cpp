#include "hb/app/certificates.hpp"

#include <fmt/format.h>

#include "hb/app/configuration.hpp"
#include "hb/app/files.hpp"
#include "hb/app/report_files.hpp"
#include "hb/app/session.hpp"
#include "hb/common/errors.hpp"
#include "hb/report/certificates.hpp"
#include "hb/report/report.hpp"

namespace hb::app {

namespace {

analysis::StationProfile run_station(const db::RunRecord& run) {
  if (run.config_json.empty()) return {};
  const std::string where = fmt::format("run {}'s stored configuration", run.id);
  try {
    return configuration_from_json(common::parse_json(run.config_json, where), where).station;
  } catch (const common::JsonError& e) {
    throw common::InputError(e.what());
  }
}

db::RunRecord existing_run(db::Store& store, int64_t run_id) {
  auto run = store.run(run_id);
  if (!run) throw common::NotFoundError(fmt::format("run {}: no such run", run_id));
  return *run;
}

// What a certificate certifies once issued: the run's fits as they stand.
std::optional<int64_t> last_fit(db::Store& store, int64_t run_id) {
  const auto fits = store.fits(run_id);
  if (fits.empty()) return std::nullopt;
  return fits.back().id;
}

report::CertificateState current(db::Store& store, int64_t run_id) {
  const auto chain = report::certificate_chain(store, run_id);
  if (chain.empty())
    throw common::InputError(
        fmt::format("run {} has no certificate (only a completed "
                    "calibration is certified)",
                    run_id));
  return chain.back();
}

}  // namespace

void certify_run(db::Store& store, int64_t run_id, const std::string& at) {
  if (store.certificate(run_id)) return;
  const db::RunRecord run = existing_run(store, run_id);
  if (run.status != common::RunStatus::completed || run.purpose != "calibration") return;
  const bool simulated = report::simulated_run(report::run_info(run));
  const analysis::StationProfile station = run_station(run);
  const auto cert = store.issue_certificate(
      run_id, certificate_prefix(station, run, store.book(), simulated),
      simulated ? db::CertificateSeries::simulated : db::CertificateSeries::calibration, at);
  db::CertificateLogRecord entry;
  entry.run_id = run_id;
  entry.number = cert.number;
  entry.at = at;
  if (station.approval_required) {
    // A draft follows the run's analysis until it is approved: no fit is fixed yet.
    entry.action = "draft";
    store.log_certificate(entry);
    store.add_event(run_id, common::EventKind::certificate,
                    fmt::format("certificate {} drafted: awaiting approval", cert.number), at);
    return;
  }
  entry.action = "issue";
  entry.fit_id = last_fit(store, run_id);
  store.log_certificate(entry);
}

CertificateChange approve_certificate(db::Store& store, int64_t run_id, const std::string& by,
                                      const std::string& at) {
  existing_run(store, run_id);
  if (by.empty()) throw common::InputError("an approval needs the approver's name");
  const report::CertificateState c = current(store, run_id);
  if (c.status != report::CertificateStatus::draft)
    throw common::InputError(
        fmt::format("run {}'s certificate {} is {} ({}): only a draft is "
                    "approved",
                    run_id, c.number, report::to_string(c.status),
                    c.issued_at.empty() ? "-" : c.issued_at.substr(0, 10)));
  db::CertificateLogRecord entry;
  entry.run_id = run_id;
  entry.number = c.number;
  entry.action = "issue";
  entry.at = at;
  entry.person = by;
  entry.fit_id = last_fit(store, run_id);
  entry.amends = c.amends;
  entry.reason = c.amend_reason;
  store.log_certificate(entry);
  store.add_event(run_id, common::EventKind::certificate,
                  fmt::format("certificate {} approved and issued by {}{}", c.number, by,
                              c.amends ? "; it replaces certificate " + *c.amends : ""),
                  at);
  return {run_id, c.number, "issued", c.amends};
}

CertificateChange approve_in_database(const std::string& db_path, int64_t run_id,
                                      const std::string& by, const std::string& report_dir) {
  auto store = open_existing_store(db_path, {});
  const auto made = approve_certificate(store, run_id, by, now_iso());
  if (!report_dir.empty()) publish(store, run_id, report_dir, {});
  return made;
}

void check_reanalysis(db::Store& store, int64_t run_id,
                      const std::optional<std::string>& amend_reason) {
  const auto chain = report::certificate_chain(store, run_id);
  const bool issued = !chain.empty() && chain.back().status == report::CertificateStatus::issued;
  if (amend_reason) {
    if (amend_reason->empty())
      throw common::InputError("--amend needs the reason for the amendment");
    if (chain.empty())
      throw common::InputError(
          fmt::format("run {} has no certificate to amend: re-analyse it without --amend", run_id));
    if (!issued)
      throw common::InputError(fmt::format(
          "run {}'s certificate {} is a draft, not issued: re-analyse it without --amend (the "
          "draft follows the analysis until it is approved)",
          run_id, chain.back().number));
    return;
  }
  if (issued)
    throw common::InputError(fmt::format(
        "run {}'s certificate {} is issued, and an issued certificate never changes under its "
        "number: give --amend REASON to issue an amended certificate that replaces it",
        run_id, chain.back().number));
}

CertificateChange amend_certificate(db::Store& store, int64_t run_id, const std::string& reason,
                                    const std::string& by, const std::string& at) {
  const db::RunRecord run = existing_run(store, run_id);
  const report::CertificateState old = current(store, run_id);
  if (old.status != report::CertificateStatus::issued)
    throw common::InputError(
        fmt::format("run {}'s certificate {} is not issued: only an issued one is amended", run_id,
                    old.number));
  const bool simulated = report::simulated_run(report::run_info(run));
  const analysis::StationProfile station = run_station(run);
  db::CertificateLogRecord entry;
  entry.run_id = run_id;
  entry.action = station.approval_required ? "draft" : "issue";
  entry.at = at;
  entry.amends = old.number;
  entry.reason = reason;
  if (!station.approval_required) entry.fit_id = last_fit(store, run_id);
  const auto made = store.amend_certificate(
      certificate_prefix(station, run, store.book(), simulated),
      simulated ? db::CertificateSeries::simulated : db::CertificateSeries::calibration, entry);
  store.add_event(
      run_id, common::EventKind::certificate,
      fmt::format("certificate {} {}{}: replaces certificate {} ({})", made.number,
                  station.approval_required ? "drafted as an amendment" : "issued as an amendment",
                  by.empty() ? "" : " by " + by, old.number, reason),
      at);
  return {run_id, made.number, made.action == "draft" ? "draft" : "issued", old.number};
}

}  // namespace hb::app
