// bench runs / show / report / correct: reading the store and applying calibrations.
#include <cmath>
#include <fstream>
#include <iostream>
#include <map>
#include <sstream>

#include <fmt/format.h>

#include "analysis.hpp"
#include "commands.hpp"
#include "errors.hpp"
#include "hb/db/store.hpp"
#include "report.hpp"
#include "run_session.hpp"
#include "util.hpp"

namespace hb::bench {

namespace {

db::Store open_existing(const std::string& path) {
  if (!std::ifstream(path)) throw UsageError(path + ": no such database");
  return open_store(path);
}

std::string opt(const std::optional<std::string>& s) { return s ? *s : "-"; }

// RFC 4180 fields: quoted fields may hold commas and doubled quotes. Fields are kept as
// written (quotes included) so passed-through columns come out byte for byte.
std::vector<std::string> split_csv(const std::string& line) {
  std::vector<std::string> out;
  std::string field;
  bool quoted = false;
  for (char c : line) {
    if (c == '"') quoted = !quoted;
    if (c == ',' && !quoted) {
      out.push_back(field);
      field.clear();
    } else {
      field += c;
    }
  }
  out.push_back(field);
  return out;
}

std::string unquote(std::string s) {
  while (!s.empty() && (s.back() == ' ' || s.back() == '\r')) s.pop_back();
  std::size_t b = 0;
  while (b < s.size() && s[b] == ' ') ++b;
  s = s.substr(b);
  if (s.size() >= 2 && s.front() == '"' && s.back() == '"') s = s.substr(1, s.size() - 2);
  return s;
}

}  // namespace

int cmd_runs(const std::string& db_path, const std::optional<std::string>& serial) {
  auto store = open_existing(db_path);
  const auto runs = store.runs(serial);
  std::cout << fmt::format("{:>5}  {:<14} {:<18} {:<12} {:<25} {:<25}\n", "id", "serial", "recipe",
                           "status", "started", "ended");
  for (const auto& r : runs)
    std::cout << fmt::format("{:>5}  {:<14} {:<18} {:<12} {:<25} {:<25}\n", r.id, r.dut_serial,
                             r.recipe_name, r.status, r.started_at, opt(r.ended_at));
  return kPassed;
}

int cmd_show(const std::string& db_path, long long run_id) {
  auto store = open_existing(db_path);
  const auto r = store.run(run_id);
  if (!r) throw UsageError(fmt::format("run {}: no such run in {}", run_id, db_path));
  std::cout << fmt::format("run {} ({})\n  recipe     {} (sha256 {})\n  status     {}{}\n", r->id,
                           r->uuid, r->recipe_name, r->recipe_sha256, r->status,
                           r->reason && !r->reason->empty() ? ": " + *r->reason : "");
  std::cout << fmt::format("  DUT        {} ({} {}, firmware {})\n", r->dut_serial, r->mag_model,
                           r->mag_serial, r->mag_firmware);
  std::cout << fmt::format("  controller {} {} ({})\n", r->coil_model, r->coil_serial,
                           r->coil_firmware);
  std::cout << fmt::format("  operator   {}\n  started    {}\n  ended      {}\n", r->operator_name,
                           r->started_at, opt(r->ended_at));
  const auto steps = store.steps(run_id);
  std::map<std::string, int> by_status;
  for (const auto& s : steps) ++by_status[s.status];
  std::cout << fmt::format("  steps      {} planned:", steps.size());
  for (const auto& [status, n] : by_status) std::cout << fmt::format(" {} {}", n, status);
  std::cout << fmt::format("\n  samples    {} valid, {} in all\n",
                           store.count_samples(run_id, true), store.count_samples(run_id, false));
  for (const auto& f : store.fits(run_id)) {
    std::cout << fmt::format("  fit {:<4}   model {:<11} at {}", f.id, f.model, f.created_at);
    if (const auto v = store.latest_validation(run_id, f.model))
      std::cout << fmt::format("  validation {} (max per-axis error {:.1f} nT)",
                               v->passed ? "PASS" : "FAIL", v->max_axis_error_nT);
    std::cout << "\n";
  }
  const auto events = store.events(run_id);
  if (!events.empty()) std::cout << "  events\n";
  for (const auto& e : events)
    std::cout << fmt::format("    {}  {}: {}\n", e.at, e.kind, e.message);
  return kPassed;
}

namespace {

int64_t resolve_run(db::Store& store, const std::optional<std::string>& serial,
                    const std::optional<long long>& run) {
  if (run) {
    if (!store.run(*run)) throw UsageError(fmt::format("run {}: no such run", *run));
    return *run;
  }
  const auto id = store.latest_completed_run(*serial);
  if (!id) throw UsageError("serial " + *serial + ": no completed run");
  return *id;
}

}  // namespace

int cmd_report(const ReportArgs& a) {
  auto store = open_existing(a.db);
  const int64_t run_id = resolve_run(store, a.serial, a.run);
  const auto doc = calibration_document(store, run_id, a.model);
  const std::string text = a.format == "json"   ? doc.dump(2) + "\n"
                           : a.format == "html" ? report_html(doc)
                                                : report_markdown(doc);
  if (a.out)
    write_file_text(*a.out, text);
  else
    std::cout << text;
  return kPassed;
}

int cmd_correct(const CorrectArgs& a) {
  nlohmann::json doc;
  std::string source;
  if (a.calibration) {
    source = *a.calibration;
    try {
      doc = nlohmann::json::parse(read_file_text(source));
    } catch (const nlohmann::json::exception& e) {  // parse_error, or out_of_range for 1e400
      throw UsageError(source + ": (document): malformed JSON: " + e.what());
    }
  } else {
    auto store = open_existing(a.db);
    source = "serial " + *a.serial;
    doc = calibration_document(store, resolve_run(store, a.serial, std::nullopt), a.model);
  }
  const auto cal = [&] {
    try {
      return calibration_from_document(doc, source, a.model);
    } catch (const calib::CalibError& e) {  // a singular or non-finite A: a bad document
      throw UsageError(source + ": parameters: " + e.what());
    }
  }();

  std::ifstream fin;
  if (a.in) {
    fin.open(*a.in);
    if (!fin) throw UsageError(*a.in + ": cannot read the input CSV");
  }
  std::istream& in = a.in ? static_cast<std::istream&>(fin) : std::cin;
  const std::string in_name = a.in ? *a.in : "stdin";
  std::ostringstream out;
  std::string line;
  if (!std::getline(in, line)) throw UsageError(in_name + ": empty input, expected a CSV header");
  if (!line.empty() && line.back() == '\r') line.pop_back();
  const auto header = split_csv(line);
  int col[3] = {-1, -1, -1};
  static const char* kNames[] = {"x_nT", "y_nT", "z_nT"};
  for (std::size_t i = 0; i < header.size(); ++i)
    for (int k = 0; k < 3; ++k)
      if (unquote(header[i]) == kNames[k]) col[k] = static_cast<int>(i);
  for (int k = 0; k < 3; ++k)
    if (col[k] < 0) throw UsageError(in_name + ": line 1: no column '" + kNames[k] + "'");
  out << line << ",x_corr_nT,y_corr_nT,z_corr_nT\n";
  int line_no = 1;
  while (std::getline(in, line)) {
    ++line_no;
    if (!line.empty() && line.back() == '\r') line.pop_back();
    if (line.empty()) continue;
    const auto fields = split_csv(line);
    calib::Vec3 W;
    for (int k = 0; k < 3; ++k) {
      const auto idx = static_cast<std::size_t>(col[k]);
      if (idx >= fields.size())
        throw UsageError(
            fmt::format("{}: line {}: missing column '{}'", in_name, line_no, kNames[k]));
      const std::string v = unquote(fields[idx]);
      char* end = nullptr;
      W[k] = std::strtod(v.c_str(), &end);
      if (v.empty() || end != v.c_str() + v.size() || !std::isfinite(W[k]))
        throw UsageError(
            fmt::format("{}: line {}: {}: '{}' is not a number", in_name, line_no, kNames[k], v));
    }
    const auto B = cal.correct(W);
    out << line << fmt::format(",{:.3f},{:.3f},{:.3f}\n", B[0], B[1], B[2]);
  }
  // Written only once every line converted: a bad line leaves no half-written output.
  if (a.out)
    write_file_text(*a.out, out.str());
  else
    std::cout << out.str();
  return kPassed;
}

}  // namespace hb::bench
