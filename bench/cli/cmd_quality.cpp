// bench approve / chart / interval / compare: the lab's quality system (docs/quality.md).
#include <iostream>
#include <memory>

#include <fmt/format.h>

#include "cli.hpp"
#include "hb/app/certificates.hpp"
#include "hb/app/files.hpp"
#include "hb/app/session.hpp"
#include "hb/common/errors.hpp"

namespace hb::cli {

namespace {

bool is_central(const std::string& db) {
  return db.rfind("postgresql://", 0) == 0 || db.rfind("postgres://", 0) == 0;
}

struct ApproveArgs {
  long long run = 0;
  std::string by;
  std::string db;
  std::string report_dir = "reports";
};

int approve(const ApproveArgs& a) {
  if (is_central(a.db))
    throw common::InputError(
        "a certificate is approved on the bench's own database, where it was drafted; the "
        "central store gets the approval with the next sync");
  auto store = app::open_existing_store(a.db, notice);
  const auto made = app::approve_certificate(store, a.run, a.by, app::now_iso());
  std::cout << fmt::format("certificate {} issued: approved by {}{}\n", made.number, a.by,
                           made.replaces ? "; it replaces certificate " + *made.replaces : "");
  if (!a.report_dir.empty()) {
    app::RunHooks hooks;
    hooks.out = &std::cout;
    hooks.err = &std::cerr;
    app::publish(store, a.run, a.report_dir, hooks);
  }
  return kPassed;
}

}  // namespace

void add_quality_commands(CLI::App& app, Commands& commands) {
  auto approved = std::make_shared<ApproveArgs>();
  auto* c_approve =
      app.add_subcommand("approve", "Approve a run's draft certificate, which issues it");
  c_approve->add_option("run", approved->run, "Run id")->required();
  c_approve->add_option("--by", approved->by, "The approver's name")->required();
  c_approve
      ->add_option("--report-dir", approved->report_dir,
                   "Folder for the issued certificate's reports")
      ->capture_default_str();
  add_db_option(*c_approve, approved->db);
  commands.push_back({c_approve, [approved] { return approve(*approved); }});
}

}  // namespace hb::cli
