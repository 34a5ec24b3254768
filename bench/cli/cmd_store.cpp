// bench runs / show / report / correct: reading the store and applying calibrations.
#include <unistd.h>

#include <filesystem>
#include <fstream>
#include <iostream>
#include <map>
#include <memory>

#include <fmt/format.h>

#include "cli.hpp"
#include "hb/analysis/correct.hpp"
#include "hb/app/central_sync.hpp"
#include "hb/app/coil_calibration.hpp"
#include "hb/app/files.hpp"
#include "hb/common/errors.hpp"
#include "hb/common/json_reader.hpp"
#include "hb/common/text.hpp"
#include "hb/report/certificates.hpp"
#include "hb/report/export.hpp"
#include "hb/report/formats.hpp"
#include "hb/report/report.hpp"
#include "hb/report/verdict.hpp"
#include "terminal.hpp"

namespace hb::cli {

namespace {

std::string opt(const std::optional<std::string>& s) { return s ? *s : "-"; }

// The listing is laid out for 100 columns wherever it goes: a terminal, a file or a pipe to
// grep get the same lines, one run each, and 100 is room for every column of a usual run.
constexpr std::size_t kListingWidth = 100;

// "2026-12-18T13:55:07.397Z" to the minute: "2026-12-18 13:55".
std::string to_the_minute(std::string iso) {
  if (iso.size() > 16 && iso[10] == 'T') iso = iso.substr(0, 10) + " " + iso.substr(11, 5);
  return iso;
}

int runs(const std::string& db_path, const std::optional<std::string>& serial, std::size_t limit) {
  auto reader = app::open_reader(db_path, notice);
  auto& store = *reader;
  const auto total = store.count_runs(serial);
  if (total == 0) {
    std::cout << (serial ? "serial " + *serial + ": no run in " + db_path : "no run in " + db_path)
              << "\n";
    return kPassed;
  }
  // Serial and recipe are what may be long; they give way before any column moves. The
  // result is a completed run's verdict or what became of any other run, so one column says
  // both; the model fitted is in `bench show`. A certificate number is never cut.
  const std::vector<common::TextColumn> columns = {
      {"id", true}, {"started (UTC)"}, {"serial", false, true}, {"recipe", false, true},
      {"purpose"},  {"result"},        {"certificate"}};
  std::vector<std::vector<std::string>> table;
  const auto rows = store.run_summaries(serial, limit);
  for (const auto& r : rows)
    table.push_back({std::to_string(r.id), to_the_minute(r.started_at), r.dut_serial, r.recipe_name,
                     r.purpose,
                     r.status == common::RunStatus::completed
                         ? std::string(report::verdict_word(report::run_verdict(r)))
                         : common::to_string(r.status),
                     r.certificate.value_or("-")});
  std::cout << common::format_table(columns, table, kListingWidth, "", 1);
  if (static_cast<std::size_t>(total) > rows.size())
    std::cout << fmt::format("({} older runs not shown; --limit N shows more)\n",
                             static_cast<std::size_t>(total) - rows.size());
  return kPassed;
}

int show(const std::string& db_path, long long run_id) {
  auto reader = app::open_reader(db_path, notice);
  auto& store = *reader;
  const auto r = store.run(run_id);
  if (!r)
    throw common::NotFoundError(
        fmt::format("run {}: no such run in {}", run_id, app::store_name(db_path)));
  WrappedLines lines(std::cout, output_width(STDOUT_FILENO));
  std::ostream out(&lines);
  auto row = [&](const std::string& label, const std::string& value) {
    out << (value.empty() ? "  " + label : fmt::format("  {:<12}{}", label, value)) << "\n";
  };
  out << fmt::format("run {} ({})\n", r->id, r->uuid);
  row("recipe", fmt::format("{} (sha256 {})", r->recipe_name, r->recipe_sha256));
  row("status", std::string(common::to_string(r->status)) +
                    (r->reason && !r->reason->empty() ? ": " + *r->reason : ""));
  // What the run came to and what it is known by, before how it got there.
  const auto fits = store.fits(run_id);
  row("verdict", std::string(report::verdict_word(report::run_verdict(store, run_id))) +
                     (fits.empty() ? "" : " (model " + fits.front().model + ")"));
  const auto certificates = report::certificate_chain(store, run_id);
  if (certificates.empty()) row("certificate", "-");
  for (auto c = certificates.rbegin(); c != certificates.rend(); ++c)
    row(c == certificates.rbegin() ? "certificate" : "", report::certificate_line(*c));
  row("DUT", fmt::format("{} ({} {}, firmware {})", r->dut_serial, r->mag_model, r->mag_serial,
                         r->mag_firmware));
  row("controller", fmt::format("{} {} ({})", r->coil_model, r->coil_serial, r->coil_firmware));
  row("operator", r->operator_name);
  row("started", r->started_at);
  row("ended", opt(r->ended_at));
  const auto steps = store.steps(run_id);
  std::map<std::string, int> by_status;
  for (const auto& s : steps) ++by_status[common::to_string(s.status)];
  std::string planned = fmt::format("{} planned:", steps.size());
  for (const auto& [status, n] : by_status) planned += fmt::format(" {} {}", n, status);
  row("steps", planned);
  row("samples", fmt::format("{} valid, {} in all", store.count_samples(run_id, true),
                             store.count_samples(run_id, false)));
  for (const auto& f : fits) {
    std::string fit = fmt::format("model {:<11} at {}", f.model, f.created_at);
    if (const auto v = store.latest_validation(run_id, f.model)) {
      const auto decision = analysis::decision_from_string(v->decision);
      fit += fmt::format("  validation {} (max per-axis error {:.1f} nT)",
                         decision ? report::verdict_word(report::decision_verdict(*decision))
                                  : std::string_view(v->decision),
                         v->max_axis_error_nT);
    }
    row(fmt::format("fit {}", f.id), fit);
  }
  const auto events = store.events(run_id);
  if (!events.empty()) out << "  events\n";
  for (const auto& e : events)
    out << fmt::format("    {}  {}: {}\n", e.at, common::to_string(e.kind), e.message);
  return kPassed;
}

// The run a report or a correction is about: the one given, else the serial's latest
// completed calibration (or its latest completed run of the given recipe).
int64_t resolve_run(db::RunReader& store, const std::optional<std::string>& serial,
                    const std::optional<long long>& run,
                    const std::optional<std::string>& recipe = std::nullopt) {
  if (run) {
    if (!store.run(*run)) throw common::NotFoundError(fmt::format("run {}: no such run", *run));
    return *run;
  }
  const auto id = recipe ? store.latest_completed_run(*serial, std::nullopt, *recipe)
                         : store.latest_completed_run(*serial, std::string("calibration"));
  if (id) return *id;
  if (store.count_runs(*serial) == 0) throw common::NotFoundError("serial " + *serial + ": no run");
  if (recipe)
    throw common::NotFoundError("serial " + *serial + ": no completed run of recipe '" + *recipe +
                                "'");
  throw common::NotFoundError(
      "serial " + *serial + ": no completed calibration (checks are shown with --recipe or --run)");
}

struct ReportArgs {
  std::string db;
  std::optional<std::string> serial;
  std::optional<long long> run;
  std::optional<std::string> recipe;
  std::string format = "md";
  std::optional<std::string> out;
  std::string model;
  std::optional<std::string> certificate;  // one of the run's certificates, not its current
};

int report(const ReportArgs& a) {
  if (!a.serial && !a.run) throw UsageError("report: give --serial SN or --run RUN");
  auto reader = app::open_reader(a.db, notice);
  auto& store = *reader;
  if (a.recipe && !a.serial) throw UsageError("report: --recipe needs --serial");
  const report::Format& format = *report::find_format(a.format);
  // A PDF on a terminal is a screenful of control characters; `--out -` still asks for it.
  if (format.binary && !a.out && isatty(STDOUT_FILENO))
    throw UsageError("report: a " + std::string(format.name) +
                     " is binary and would garble the terminal: give --out FILE, or --out - to "
                     "write it to standard output anyway");
  // A coil-system calibration has a certificate of its own.
  const auto coil =
      a.run ? app::coil_system_report(a.db, *a.run, std::string(format.name)) : std::nullopt;
  std::string text;
  if (coil) {
    text = *coil;
  } else {
    const int64_t run = resolve_run(store, a.serial, a.run, a.recipe);
    text =
        format.render(a.certificate ? report::build_certificate_report(store, run, *a.certificate)
                                    : report::build_report(store, run, a.model));
  }
  if (a.out && *a.out != "-")
    app::write_file_text(*a.out, text);
  else
    std::cout << text;
  return kPassed;
}

struct CorrectArgs {
  std::optional<std::string> calibration;
  std::optional<std::string> serial;
  std::string db;
  std::string model;
  std::optional<std::string> in, out;
  bool with_uncertainty = false;
  std::optional<std::string> temperature_column;
};

int correct(const CorrectArgs& a) {
  if (!a.calibration && !a.serial)
    throw UsageError("correct: give --calibration FILE or --serial SN");
  nlohmann::json doc;
  std::string source;
  if (a.calibration) {
    source = *a.calibration;
    try {
      doc = common::parse_json(common::read_text_file(source), source);
    } catch (const common::JsonError& e) {
      throw common::InputError(e.what());
    }
  } else {
    auto reader = app::open_reader(a.db, notice);
    auto& store = *reader;
    source = "serial " + *a.serial;
    doc = report::render_json(
        report::build_report(store, resolve_run(store, a.serial, std::nullopt), a.model));
  }
  const auto cal = analysis::calibration_from_document(doc, source, a.model);
  std::optional<analysis::CorrectionBudget> budget;
  if (a.with_uncertainty) budget = analysis::correction_budget_from_document(doc, source);
  std::ifstream fin;
  if (a.in) {
    fin.open(*a.in, std::ios::binary);
    if (!fin) throw common::InputError(*a.in + ": cannot read the input CSV");
  }
  std::istream& in = a.in ? static_cast<std::istream&>(fin) : std::cin;
  const std::string in_name = a.in ? *a.in : "stdin";
  const double range_nT = analysis::reading_range_nT(doc);
  const auto validity = analysis::validity_from_document(doc, source);
  const analysis::Validity* where = validity ? &*validity : nullptr;
  std::optional<analysis::TemperatureCorrection> temperature;
  if (a.temperature_column)
    temperature =
        analysis::temperature_correction_from_document(doc, source, *a.temperature_column);
  const analysis::TemperatureCorrection* at_T = temperature ? &*temperature : nullptr;
  if (!a.out) {
    // Row by row as they convert: a bad line stops the output there, with exit status 2.
    analysis::correct_csv(in, in_name, std::cout, cal, budget ? &*budget : nullptr, range_nT, where,
                          at_T);
    return kPassed;
  }
  // Into a file beside the output, renamed over it once every line converted: a bad line
  // leaves no half-written output, and a file of any length takes no more memory than a row.
  const std::filesystem::path target(*a.out);
  const std::filesystem::path partial = target.string() + ".partial";
  auto discard = [&partial] {
    std::error_code ec;
    std::filesystem::remove(partial, ec);
  };
  try {
    if (target.has_parent_path()) std::filesystem::create_directories(target.parent_path());
    std::ofstream fout(partial, std::ios::binary | std::ios::trunc);
    if (!fout) throw common::InputError(*a.out + ": cannot write the file");
    analysis::correct_csv(in, in_name, fout, cal, budget ? &*budget : nullptr, range_nT, where,
                          at_T);
    fout.close();
    if (!fout) throw common::InputError(*a.out + ": write failed");
    std::filesystem::rename(partial, target);
  } catch (const std::filesystem::filesystem_error& e) {
    discard();
    throw common::InputError(*a.out + ": cannot write the file (" + e.code().message() + ")");
  } catch (...) {
    discard();  // and the refusal goes on as it was
    throw;
  }
  return kPassed;
}

struct ExportArgs {
  long long run = 0;
  std::string what;
  std::string format = "csv";
  std::optional<std::string> out;
  std::string db;
};

int export_run(const ExportArgs& a) {
  auto reader = app::open_reader(a.db, notice);
  const auto what = a.what == "samples"      ? report::ExportWhat::samples
                    : a.what == "steps"      ? report::ExportWhat::steps
                    : a.what == "validation" ? report::ExportWhat::validation
                                             : report::ExportWhat::fits;
  const std::string text = report::export_run(
      *reader, a.run, what,
      a.format == "json" ? report::ExportFormat::json : report::ExportFormat::csv);
  if (a.out)
    app::write_file_text(*a.out, text);
  else
    std::cout << text;
  return kPassed;
}

std::vector<std::string> model_names() {
  std::vector<std::string> names;
  for (const auto m : calib::all_models()) names.emplace_back(calib::to_string(m));
  return names;
}

}  // namespace

namespace {

// These commands read through a RunReader, so the central store serves them too.
constexpr const char* kReaderDb = "SQLite database, or postgresql://… (the fleet's central store)";

}  // namespace

void add_store_commands(CLI::App& app, Commands& commands) {
  struct ListArgs {
    std::string db;
    std::optional<std::string> serial;
    std::size_t limit = 50;
  };
  auto list = std::make_shared<ListArgs>();
  auto* c_runs = app.add_subcommand("runs", "List stored runs, newest first");
  add_db_option(*c_runs, list->db)->description(kReaderDb);
  c_runs->add_option("--serial", list->serial, "Only runs of this DUT serial");
  c_runs->add_option("--limit", list->limit, "At most this many runs")->capture_default_str();
  commands.push_back({c_runs, [list] { return runs(list->db, list->serial, list->limit); }});

  struct ShowArgs {
    std::string db;
    long long run = 0;
  };
  auto shown = std::make_shared<ShowArgs>();
  auto* c_show = app.add_subcommand("show", "Show one stored run");
  c_show->add_option("run", shown->run, "Run id")->required();
  add_db_option(*c_show, shown->db)->description(kReaderDb);
  commands.push_back({c_show, [shown] { return show(shown->db, shown->run); }});

  auto rep = std::make_shared<ReportArgs>();
  auto* c_report = app.add_subcommand(
      "report", "Report a calibration (a serial's latest completed calibration, or a run)");
  auto* o_serial = c_report->add_option("--serial", rep->serial, "DUT serial");
  auto* o_run = c_report->add_option("--run", rep->run, "Run id");
  o_serial->excludes(o_run);
  c_report
      ->add_option("--recipe", rep->recipe,
                   "With --serial: its latest completed run of this recipe (default: its "
                   "latest completed calibration)")
      ->excludes(o_run);
  std::vector<std::string> formats;
  for (const auto& f : report::formats()) formats.emplace_back(f.name);
  c_report->add_option("--format", rep->format, report::format_names())
      ->check(CLI::IsMember(formats))
      ->capture_default_str();
  c_report->add_option("--out", rep->out,
                       "Output file (default: stdout, which refuses a PDF on a terminal; - "
                       "writes to stdout anyway)");
  c_report->add_option("--model", rep->model, "Model (default: the run's primary model)")
      ->check(CLI::IsMember(model_names()));
  c_report->add_option("--certificate", rep->certificate,
                       "One of the run's certificates, as it stands (e.g. a superseded one)");
  add_db_option(*c_report, rep->db)->description(kReaderDb);
  commands.push_back({c_report, [rep] { return report(*rep); }});

  auto exp = std::make_shared<ExportArgs>();
  auto* c_export = app.add_subcommand(
      "export", "A run's samples, steps, validation or fits as CSV (RFC 4180) or JSON");
  c_export->add_option("run", exp->run, "Run id")->required();
  c_export->add_option("--what", exp->what, "samples | steps | validation | fits")
      ->required()
      ->check(CLI::IsMember({"samples", "steps", "validation", "fits"}));
  c_export->add_option("--format", exp->format, "csv | json")
      ->check(CLI::IsMember({"csv", "json"}))
      ->capture_default_str();
  c_export->add_option("--out", exp->out, "Output file (default: stdout)");
  add_db_option(*c_export, exp->db)->description(kReaderDb);
  commands.push_back({c_export, [exp] { return export_run(*exp); }});

  auto cor = std::make_shared<CorrectArgs>();
  auto* c_correct =
      app.add_subcommand("correct", "Apply a calibration to readings (CSV x_nT,y_nT,z_nT)");
  auto* o_cal =
      c_correct->add_option("--calibration", cor->calibration, "Calibration document (JSON)");
  auto* o_cser =
      c_correct->add_option("--serial", cor->serial, "Use the stored calibration of this serial");
  o_cal->excludes(o_cser);
  c_correct->add_option("--model", cor->model, "Model to apply (default: the document's)")
      ->check(CLI::IsMember(model_names()));
  c_correct->add_option("--in", cor->in, "Input CSV (default: stdin)");
  c_correct->add_option("--temperature-column", cor->temperature_column,
                        "Column of the sensor's temperature in °C: apply a thermal "
                        "calibration's temperature model at each row's temperature");
  c_correct->add_option("--out", cor->out, "Output CSV (default: stdout)");
  c_correct->add_flag(
      "--with-uncertainty", cor->with_uncertainty,
      "Add x_U_nT,y_U_nT,z_U_nT: the expanded uncertainty (95 %) of each corrected "
      "reading after a fresh power-up (needs a document with an uncertainty budget)");
  add_db_option(*c_correct, cor->db)
      ->description("With --serial: SQLite database, or postgresql://… (the central store)");
  commands.push_back({c_correct, [cor] { return correct(*cor); }});
}

}  // namespace hb::cli
