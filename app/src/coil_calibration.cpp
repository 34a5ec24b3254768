#include "hb/app/coil_calibration.hpp"

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <filesystem>
#include <ostream>

#include <fmt/format.h>

#include "hb/app/central_sync.hpp"
#include "hb/app/files.hpp"
#include "hb/app/instrument_lease.hpp"
#include "hb/app/report_files.hpp"
#include "hb/app/session.hpp"
#include "hb/cage/coil_system_budget.hpp"
#include "hb/common/dates.hpp"
#include "hb/common/errors.hpp"
#include "hb/report/coil_system.hpp"

namespace hb::app {

namespace {

using common::Json;
using common::JsonReader;

cage::CageConfig cage_settings(const Configuration& config) {
  try {
    return cage::cage_config_from_json(JsonReader(config.cage, config.source, "cage"));
  } catch (const common::JsonError& e) {
    throw common::InputError(e.what());
  }
}

// The reference's certificate the calibration is traced to: required, and valid on `day`.
const analysis::StationProfile::ReferenceMagnetometer& reference_certificate(
    const Configuration& config, const std::string& day) {
  const auto& ref = config.station.reference_magnetometer;
  if (!ref)
    throw common::InputError(
        config.source +
        ": a coil-system calibration is traced to the reference magnetometer's certificate: "
        "give station.reference_magnetometer (certificate, U_nT, due)");
  if (ref->due < day.substr(0, 10))
    throw common::InputError(fmt::format(
        "{}: the reference magnetometer's certificate {} was due {}: recalibrate it first",
        config.source, ref->certificate, ref->due));
  return *ref;
}

db::CoilPointRecord point_record(int64_t run_id, int idx, const cage::CoilSystemPoint& p) {
  db::CoilPointRecord r;
  r.run_id = run_id;
  r.idx = idx;
  r.axis = static_cast<int>(p.axis);
  r.set_A = p.set_A;
  r.samples = static_cast<int64_t>(p.samples);
  r.current_A = p.current_A;
  r.current_sd_A = p.current_sd_A;
  r.field_nT = p.field_nT;
  r.field_sd_nT = p.field_sd_nT;
  return r;
}

std::string write_coil_reports(const report::CoilSystemCertificate& c, const std::string& dir) {
  std::string date = c.run.started_at.substr(0, 10);
  std::erase(date, '-');
  // One folder for the cage's calibrations, as a sensor's reports have theirs.
  const std::string base = dir + "/coil-system/coil-system_" + date + "_" + c.run.uuid.substr(0, 8);
  std::filesystem::create_directories(dir + "/coil-system");
  write_new_file(base + ".pdf", report::render_coil_system_pdf(c));
  write_new_file(base + ".json", report::render_coil_system_json(c));
  write_new_file(base + ".md", report::render_coil_system_md(c));
  return base;
}

}  // namespace

bool is_coil_system_recipe_text(const std::string& text) {
  try {
    const Json j = common::parse_json(text, "recipe");
    return j.is_object() && j.contains("kind") && j["kind"] == "coil-system";
  } catch (const std::exception&) {
    return false;  // not ours to explain: the DUT recipe loader reads it and says why
  }
}

bool is_coil_system_recipe(const std::string& path) {
  try {
    return is_coil_system_recipe_text(common::read_text_file(path));
  } catch (const std::exception&) {
    return false;
  }
}

std::optional<std::string> coil_system_report(const std::string& db_path, int64_t run_id,
                                              const std::string& format) {
  if (is_central_uri(db_path) || !std::filesystem::exists(db_path)) return std::nullopt;
  db::Store store = db::Store::open(db_path);
  const auto record = store.coil_calibration_of_run(run_id);
  const auto run = store.run(run_id);
  if (!record || !run) return std::nullopt;
  const auto c = report::coil_system_certificate(*run, *record);
  if (format == "pdf") return report::render_coil_system_pdf(c);
  if (format == "json") return report::render_coil_system_json(c);
  if (format == "md") return report::render_coil_system_md(c);
  throw common::InputError("run " + std::to_string(run_id) +
                           " is a coil-system calibration: its certificate is rendered as pdf, "
                           "json or md, not " +
                           format);
}

CoilSystemRecipe load_coil_system_recipe(const std::string& path) {
  try {
    CoilSystemRecipe r;
    r.path = path;
    r.text = common::read_text_file(path);
    const Json doc = common::parse_json(r.text, path);
    const JsonReader j(doc, path);
    j.object({"$schema", "recipe", "format_version", "kind", "description", "sweep", "valid_days"});
    r.name = j.at("recipe").string(true);
    if (j.at("format_version").integer(1, 1000) != 1)
      j.at("format_version").fail("this program reads format version 1");
    j.at("kind").choice({"coil-system"});
    if (const auto v = j.get("description")) r.description = v->string();
    const JsonReader s = j.at("sweep");
    s.object({"max_current_A", "levels", "settle_s", "samples"});
    r.sweep.max_current_A = s.at("max_current_A").number(common::Bound::positive);
    r.sweep.levels = static_cast<std::size_t>(s.at("levels").integer(21, 10001));
    if (const auto v = s.get("settle_s")) r.sweep.settle_s = v->number(common::Bound::non_negative);
    if (const auto v = s.get("samples")) r.sweep.samples = v->count(100000);
    if (const auto v = j.get("valid_days")) r.valid_days = static_cast<int>(v->integer(1, 3660));
    return r;
  } catch (const common::JsonError& e) {
    throw common::InputError(e.what());
  }
}

std::string coil_system_plan_text(const CoilSystemRecipe& recipe, const Configuration& config) {
  const auto settings = cage_settings(config);
  const auto& sw = recipe.sweep;
  if (sw.max_current_A > settings.limits.current_limit_A)
    throw common::InputError(
        fmt::format("{}: sweep.max_current_A {} A is beyond the cage's current limit {} A",
                    recipe.path, sw.max_current_A, settings.limits.current_limit_A));
  // Per axis: the ramp from 0 to −max, the sweep up to +max, back to 0; a settle per level.
  const double slew_s = 4.0 * sw.max_current_A / settings.limits.ramp_A_per_s;
  const double lab_s = 3.0 * (slew_s + static_cast<double>(sw.levels) * sw.settle_s);
  return fmt::format(
      "coil-system recipe '{}': each supply swept from -{} A to +{} A in {} levels, the others "
      "at 0 A ({} points), {} reference readings per level after {} s; K and B_ambient fitted "
      "with their uncertainty budget; valid {} days\nestimated lab time: ~{:.0f} s\n",
      recipe.name, sw.max_current_A, sw.max_current_A, sw.levels, 3 * sw.levels, sw.samples,
      sw.settle_s, recipe.valid_days, lab_s);
}

CoilRunEnd run_coil_system_recipe(const CoilSystemRecipe& recipe, const CoilRun& run,
                                  std::ostream* out, std::ostream* err) {
  const auto settings = cage_settings(run.config);
  if (run.config.reference_magnetometer == "none")
    throw common::InputError(run.config.source +
                             ": a coil-system recipe needs a reference_magnetometer");
  if (recipe.sweep.max_current_A > settings.limits.current_limit_A)
    throw common::InputError(
        fmt::format("{}: sweep.max_current_A {} A is beyond the cage's "
                    "current limit {} A",
                    recipe.path, recipe.sweep.max_current_A, settings.limits.current_limit_A));
  const auto& ref_cert = reference_certificate(run.config, now_iso());
  if (!run.report_dir.empty()) check_writable_folder(run.report_dir, "--report-dir");
  db::Store store = db::Store::open(run.db_path);
  const std::string station = station_id(store, run.config);

  // The sweep sets currents, not fields: a cage not calibrated yet is driven with a placeholder
  // calibration the sweep never uses.
  Configuration c = run.config;
  if (!c.cage.contains("coil_matrix_nT_per_A")) {
    c.cage["coil_matrix_nT_per_A"] = {{1.0, 0.0, 0.0}, {0.0, 1.0, 0.0}, {0.0, 0.0, 1.0}};
    c.cage["ambient_nT"] = {0.0, 0.0, 0.0};
  }
  const auto lease = InstrumentLease::take(run.db_path, "running recipe '" + recipe.name + "'");
  InstrumentSet b = make_instruments(c, run.instruments);
  auto* cage = dynamic_cast<cage::SupplyCage*>(b.coil.get());
  if (cage == nullptr || !b.reference)
    throw common::InputError(run.config.source +
                             ": a coil-system recipe needs a supply cage (sim-supplies or "
                             "scpi-supplies://…) with a reference magnetometer");
  const auto coil_id = cage->identify();
  const auto ref_id = b.reference->identify();

  // The reference is the run's magnetometer: it is what the sweep reads.
  db::RunRecord r =
      new_run_record(recipe.name, recipe.text, run.config, run.operator_name, b, coil_id, ref_id);
  r.dut_serial = "coil-system " + coil_id.serial;
  r.purpose = "calibration";
  auto started = store.start_run(r, {});
  CoilRunEnd end;
  end.run_id = started.id;
  if (err)
    *err << fmt::format("run {} ({}): coil-system recipe '{}', reference {} {}, {} points\n",
                        started.id, r.uuid, recipe.name, ref_id.model, ref_id.serial,
                        3 * recipe.sweep.levels)
         << std::flush;

  cage::CoilSystemSweep sweep;
  sweep.max_current_A = recipe.sweep.max_current_A;
  sweep.levels = recipe.sweep.levels;
  sweep.settle_s = recipe.sweep.settle_s;
  sweep.samples = recipe.sweep.samples;
  std::vector<cage::CoilSystemPoint> points;
  try {
    points = cage::sweep_coil_system(*cage, *b.reference, *b.clock, sweep);
  } catch (const instruments::InstrumentError& e) {
    store.finish_run(started.id, common::RunStatus::failed, e.what(),
                     b.clock->wall_time_iso(b.clock->now_s()));
    started.lease.release_and_remove();
    throw;
  }
  std::vector<db::CoilPointRecord> rows;
  for (std::size_t k = 0; k < points.size(); ++k)
    rows.push_back(point_record(started.id, static_cast<int>(k), points[k]));
  store.add_coil_points(started.id, rows);
  cage::CoilBudgetInputs inputs;
  inputs.reference_U_nT = ref_cert.U_nT;
  inputs.current_readback_rel = settings.current_readback_rel;
  const auto evaluation = cage::evaluate_coil_system(points, inputs);
  const std::string ended = b.clock->wall_time_iso(b.clock->now_s());
  store.finish_run(started.id, common::RunStatus::completed, "", ended);
  started.lease.release_and_remove();

  const auto stored = store.run(started.id);
  const bool simulated = run.config.coil == "sim-supplies" || ref_id.model.starts_with("HB-Sim");
  const auto cert = store.issue_certificate(
      started.id, certificate_prefix(run.config.station, *stored, store.book(), simulated) + "K",
      simulated ? db::CertificateSeries::simulated_coil_system : db::CertificateSeries::coil_system,
      ended);
  Json doc = {{"number", cert.number}};  // first, as a reader looks for it
  doc.update(cage::to_json(evaluation));
  doc["reference"] = {{"model", ref_id.model},
                      {"serial", ref_id.serial},
                      {"certificate", ref_cert.certificate},
                      {"U_nT", ref_cert.U_nT}};
  std::string due =
      common::iso_date(*common::iso_day(ended) + std::chrono::days{recipe.valid_days});
  if (ref_cert.due < due) due = ref_cert.due;  // no later than the standard it rests on
  db::CoilCalibrationRecord record{started.id, cert.number,          station,   ended,
                                   due,        ref_cert.certificate, doc.dump()};
  store.set_coil_calibration(record);
  store.set_run_traceability({started.id, std::nullopt, ref_cert.certificate});
  end.status = common::RunStatus::completed;
  end.number = cert.number;
  end.coil_system = doc;
  if (out)
    *out << fmt::format("run {} completed: {} levels stored in {}\n", started.id, points.size(),
                        run.db_path);
  if (!run.report_dir.empty()) {
    try {
      end.report_base = write_coil_reports(
          report::coil_system_certificate(*store.run(started.id), record), run.report_dir);
    } catch (const std::exception& e) {
      store.add_event(started.id, common::EventKind::report_failed, e.what(), now_iso());
      if (err)
        *err << "bench: run " << started.id << ": the report could not be written: " << e.what()
             << "\n";
    }
  }
  return end;
}

void apply_coil_calibration(db::Store& store, Configuration& config, const std::string& date_iso) {
  if (!config.station.coil_calibration) return;
  const std::string& number = *config.station.coil_calibration;
  const auto record = store.coil_calibration(number);
  if (!record)
    throw common::InputError(fmt::format(
        "{}: station.coil_calibration {}: this bench's database holds no coil calibration of "
        "that number (run recipes/coil-system.json first)",
        config.source, number));
  const std::string here = station_id(store, config);
  if (record->station_id != here)
    throw common::InputError(
        fmt::format("{}: coil calibration {} was made on station {}, not on this one ({})",
                    config.source, number, record->station_id, here));
  if (record->due < date_iso.substr(0, 10))
    throw common::InputError(
        fmt::format("{}: coil calibration {} was due {}: run "
                    "recipes/coil-system.json again",
                    config.source, number, record->due));
  if (config.coil != "sim-supplies" && !config.coil.starts_with("scpi-supplies://"))
    throw common::InputError(fmt::format(
        "{}: station.coil_calibration names a supply cage's calibration, but the coil is '{}'",
        config.source, config.coil));
  const Json doc = Json::parse(record->document_json);
  config.cage["coil_matrix_nT_per_A"] = doc["matrix_nT_per_A"];
  config.cage["ambient_nT"] = doc["ambient_nT"];
  auto& u = config.station.uncertainty;
  u.coil_constant_rel = doc["dut_terms"]["coil_constant_rel"].get<double>();
  u.orthogonality_deg = doc["dut_terms"]["orthogonality_deg"].get<double>();
  u.residual_field_nT = doc["dut_terms"]["residual_field_nT"].get<double>();
}

void record_traceability(db::Store& store, int64_t run_id, const Configuration& config) {
  db::RunTraceabilityRecord t;
  t.run_id = run_id;
  const auto& st = config.station;
  if (st.coil_calibration) {
    t.coil_calibration = st.coil_calibration;
    if (const auto record = store.coil_calibration(*st.coil_calibration))
      t.reference_certificate = record->reference_certificate;
  } else if (st.reference_magnetometer) {
    t.reference_certificate = st.reference_magnetometer->certificate;
  } else if (!st.reference.certificate.empty()) {
    t.reference_certificate = st.reference.certificate;
  }
  if (t.coil_calibration || t.reference_certificate) store.set_run_traceability(t);
}

namespace {

// What a run rests on, read from the configuration it stored: a supply cage's coil
// calibration and the reference magnetometer's certificate, else the station reference's.
struct Rests {
  std::optional<std::string> coil_calibration;
  std::optional<std::string> reference;
};

Rests rests_of(const db::RunRecord& run) {
  Rests r;
  Json config;
  try {
    config = Json::parse(run.config_json);
  } catch (const std::exception&) {
    return r;  // a run stored without a readable configuration rests on nothing named
  }
  if (!config.contains("station") || !config["station"].is_object()) return r;
  const Json& st = config["station"];
  const auto text = [](const Json& o, const char* key) -> std::optional<std::string> {
    if (o.is_object() && o.contains(key) && o[key].is_string() &&
        !o[key].get<std::string>().empty())
      return o[key].get<std::string>();
    return std::nullopt;
  };
  r.coil_calibration = text(st, "coil_calibration");
  if (st.contains("reference_magnetometer"))
    r.reference = text(st["reference_magnetometer"], "certificate");
  if (!r.reference && st.contains("reference")) r.reference = text(st["reference"], "certificate");
  if (is_coil_system_recipe_text(run.recipe_text)) r.coil_calibration.reset();
  return r;
}

// The same list as the bench database's query, from any store's runs: the fleet's central
// store holds every run with its configuration and certificate, not the bench's tables of
// what each run rests on.
std::vector<TracedCertificate> trace_runs(db::RunReader& reader, const std::string& number) {
  const auto runs = reader.runs(std::nullopt);
  std::vector<std::string> standards{number};
  for (const auto& run : runs)
    if (is_coil_system_recipe_text(run.recipe_text) && rests_of(run).reference == number)
      if (const auto c = reader.certificate(run.id)) standards.push_back(c->number);
  const auto is_standard = [&](const std::optional<std::string>& n) {
    return n && std::find(standards.begin(), standards.end(), *n) != standards.end();
  };
  std::vector<TracedCertificate> out;
  for (const auto& run : runs) {
    const Rests r = rests_of(run);
    if (!is_standard(r.coil_calibration) && !is_standard(r.reference)) continue;
    if (const auto c = reader.certificate(run.id))
      out.push_back({c->number, run.id, run.dut_serial, run.recipe_name, c->issued_at,
                     r.coil_calibration.value_or(r.reference.value_or(""))});
  }
  std::sort(out.begin(), out.end(),
            [](const auto& a, const auto& b) { return a.number < b.number; });
  return out;
}

}  // namespace

std::vector<TracedCertificate> trace_certificates(const std::string& db_path,
                                                  const std::string& number) {
  if (is_central_uri(db_path)) {
    const auto reader = open_reader(db_path);
    return trace_runs(*reader, number);
  }
  if (!std::filesystem::exists(db_path))
    throw common::NotFoundError(db_path + ": no such database");
  db::Store store = db::Store::open(db_path);
  std::vector<TracedCertificate> out;
  for (const auto& t : store.trace(number))
    out.push_back({t.number, t.run_id, t.dut_serial, t.recipe_name, t.issued_at, t.via});
  return out;
}

}  // namespace hb::app
