// bench approve / chart / interval / compare: the lab's quality system (docs/quality.md).
#include <algorithm>
#include <iostream>
#include <memory>

#include <fmt/format.h>
#include <fmt/ranges.h>

#include "cli.hpp"
#include "hb/app/central_sync.hpp"
#include "hb/app/certificates.hpp"
#include "hb/app/files.hpp"
#include "hb/app/session.hpp"
#include "hb/common/errors.hpp"
#include "hb/report/control_charts.hpp"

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

struct ChartArgs {
  std::string serial;
  std::string param;
  std::string format = "json";
  std::optional<std::string> out;
  std::string db;
  std::optional<std::string> config;
};

report::FrozenLimits frozen_limits(const std::optional<std::string>& config,
                                   const std::string& serial) {
  const auto station = app::load_configuration(config).station;
  const auto it = station.control_limits.find(serial);
  return it == station.control_limits.end() ? report::FrozenLimits{} : it->second;
}

int chart(const ChartArgs& a) {
  if (!a.param.empty() &&
      std::find(report::chart_parameters().begin(), report::chart_parameters().end(), a.param) ==
          report::chart_parameters().end())
    throw UsageError(fmt::format("chart: no parameter '{}' ({})", a.param,
                                 fmt::join(report::chart_parameters(), ", ")));
  if (a.format == "pdf" && !a.out) throw UsageError("chart: a pdf needs --out FILE");
  auto reader = app::open_reader(a.db, notice);
  const auto charts =
      report::build_control_charts(*reader, a.serial, frozen_limits(a.config, a.serial));
  const std::string text = a.format == "json"
                               ? report::control_charts_json(charts, a.param).dump(2) + "\n"
                           : a.format == "svg" ? report::render_control_charts_svg(charts, a.param)
                                               : report::render_control_charts_pdf(charts, a.param);
  if (a.out && *a.out != "-")
    app::write_file_text(*a.out, text);
  else
    std::cout << text;
  return kPassed;
}

struct IntervalArgs {
  std::string serial;
  std::string format = "text";
  std::string db;
};

int interval(const IntervalArgs& a) {
  auto reader = app::open_reader(a.db, notice);
  const auto p = report::history_interval(*reader, a.serial);
  if (a.format == "json")
    std::cout << report::interval_json(p, a.serial).dump(2) << "\n";
  else
    std::cout << report::interval_text(p, a.serial);
  return kPassed;
}

struct CompareArgs {
  std::string serial;
  std::string format = "text";
  std::string db;
};

int compare(const CompareArgs& a) {
  auto reader = app::open_reader(a.db, notice);
  const auto c = report::compare_benches(*reader, a.serial);
  if (c.benches.empty())
    throw common::NotFoundError("serial " + a.serial + ": no completed run in " +
                                app::store_name(a.db));
  if (a.format == "json")
    std::cout << report::comparison_json(c).dump(2) << "\n";
  else
    std::cout << report::comparison_text(c);
  return c.any_flagged() ? kValidationFailed : kPassed;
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

  auto charted = std::make_shared<ChartArgs>();
  auto* c_chart = app.add_subcommand(
      "chart", "Control charts of a check standard: individuals, moving range, rules broken");
  c_chart->add_option("--serial", charted->serial, "The check standard's serial")->required();
  c_chart->add_option("--param", charted->param, "One parameter (default: every one)");
  c_chart->add_option("--format", charted->format, "json, svg or pdf")
      ->check(CLI::IsMember({"json", "svg", "pdf"}))
      ->capture_default_str();
  c_chart->add_option("--out", charted->out, "Write to FILE (default: standard output)");
  c_chart->add_option("--config", charted->config,
                      "Bench configuration whose station.control_limits freeze the limits");
  add_db_option(*c_chart, charted->db);
  commands.push_back({c_chart, [charted] { return chart(*charted); }});

  auto iv = std::make_shared<IntervalArgs>();
  auto* c_interval = app.add_subcommand(
      "interval", "Propose a recalibration interval from a serial's calibration history");
  c_interval->add_option("--serial", iv->serial, "The serial")->required();
  c_interval->add_option("--format", iv->format, "text or json")
      ->check(CLI::IsMember({"text", "json"}))
      ->capture_default_str();
  add_db_option(*c_interval, iv->db);
  commands.push_back({c_interval, [iv] { return interval(*iv); }});

  auto cmp = std::make_shared<CompareArgs>();
  auto* c_compare = app.add_subcommand(
      "compare", "Compare a travelling sensor's results between benches (En numbers)");
  c_compare->add_option("--serial", cmp->serial, "The travelling sensor's serial")->required();
  c_compare->add_option("--format", cmp->format, "text or json")
      ->check(CLI::IsMember({"text", "json"}))
      ->capture_default_str();
  add_db_option(*c_compare, cmp->db)->description("The central store (postgresql://…), or FILE");
  commands.push_back({c_compare, [cmp] { return compare(*cmp); }});
}

}  // namespace hb::cli
