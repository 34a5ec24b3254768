// The supply cage's own commands. bench safe: the coil system to its safe state, e.g. after a
// host was killed mid-run (a supply cage has no watchdog of its own, so this is what a person
// runs before touching it). bench calibrate-coils: K and B_ambient measured with the reference.
// bench run of a coil-system recipe: the same, stored and numbered. bench trace: what rests on
// a standard.
#include <cstdio>
#include <fstream>
#include <iostream>
#include <memory>

#include <fmt/format.h>

#include "cli.hpp"
#include "hb/app/coil_calibration.hpp"
#include "hb/app/coil_system.hpp"
#include "hb/app/instrument_factory.hpp"
#include "hb/common/errors.hpp"

namespace hb::cli {

namespace {

struct SafeArgs {
  std::optional<std::string> config;
  std::string db;
  std::optional<std::string> coil;
};

int safe(const SafeArgs& a) {
  auto config = app::load_configuration(a.config);
  app::override_instruments(config, a.coil, std::nullopt, std::nullopt);
  std::printf("%s\n", app::make_safe(config, a.db).c_str());
  return kPassed;
}

struct CalibrateArgs {
  std::optional<std::string> config;
  std::string db;
  std::optional<std::string> out;
  app::CoilSweepOptions sweep;
};

int calibrate(const CalibrateArgs& a) {
  const auto config = app::load_configuration(a.config);
  const auto result = app::calibrate_coil_system(config, a.db, a.sweep);
  const std::string text = result.dump(2) + "\n";
  std::fputs(text.c_str(), stdout);
  if (a.out) {
    std::ofstream f(*a.out);
    f << common::Json{{"cage", result["cage"]}}.dump(2) << "\n";
    if (!f) throw common::InputError("--out " + *a.out + ": cannot write");
  }
  return kPassed;
}

struct TraceArgs {
  std::string number;
  std::string db;
  bool json = false;
};

int trace(const TraceArgs& a) {
  const auto rows = app::trace_certificates(a.db, a.number);
  if (a.json) {
    common::Json out = common::Json::array();
    for (const auto& r : rows)
      out.push_back({{"certificate", r.number},
                     {"run", r.run_id},
                     {"serial", r.serial},
                     {"recipe", r.recipe},
                     {"issued", r.issued_at},
                     {"via", r.via}});
    std::cout << out.dump(2) << "\n";
    return kPassed;
  }
  if (rows.empty()) {
    std::cout << "no certificate rests on " << a.number << " in " << a.db << "\n";
    return kPassed;
  }
  std::cout << fmt::format("{:<34} {:>5}  {:<26} {:<20} {}\n", "certificate", "run", "serial",
                           "issued", "via");
  for (const auto& r : rows)
    std::cout << fmt::format("{:<34} {:>5}  {:<26} {:<20} {}\n", r.number, r.run_id, r.serial,
                             r.issued_at.substr(0, 19), r.via);
  std::cout << rows.size()
            << (rows.size() == 1 ? " certificate rests on " : " certificates rest on ") << a.number
            << "\n";
  return kPassed;
}

}  // namespace

int run_coil_system(const CoilRecipeArgs& a) {
  const auto recipe = app::load_coil_system_recipe(a.recipe);
  app::CoilRun run;
  run.config = app::load_configuration(a.config);
  app::override_instruments(run.config, a.coil, std::nullopt, std::nullopt);
  run.instruments.seed = a.seed;
  run.instruments.sim_speed = a.sim_speed;
  run.operator_name = a.operator_name;
  run.db_path = a.db;
  run.report_dir = a.report_dir;
  app::CoilRunEnd end;
  try {
    end = app::run_coil_system_recipe(recipe, run, &std::cout, &std::cerr);
  } catch (const instruments::InstrumentError& e) {
    std::cerr << "bench: the coil-system run failed, the supplies were made safe: " << e.what()
              << "\n";
    std::cout << "RESULT: FAULT\n";
    return kFault;
  }
  // The result in a few lines; the certificate and its JSON hold the rest.
  const auto& d = end.coil_system;
  const auto& U = d["expanded_uncertainties"];
  std::cout << "K (nT/A) ± U (k = 2), column j: supply j\n";
  for (std::size_t i = 0; i < 3; ++i) {
    std::cout << "  "
              << "xyz"[i];
    for (std::size_t j = 0; j < 3; ++j)
      std::cout << fmt::format("  {:>11.2f} ± {:>5.2f}", d["matrix_nT_per_A"][i][j].get<double>(),
                               U["matrix_nT_per_A"][i][j].get<double>());
    std::cout << "\n";
  }
  std::cout << "B_ambient (nT) ± U:";
  for (std::size_t i = 0; i < 3; ++i)
    std::cout << fmt::format("  {:.2f} ± {:.2f}", d["ambient_nT"][i].get<double>(),
                             U["ambient_nT"][i].get<double>());
  std::cout << "\nlinearity (ppm of full scale):";
  for (const auto& v : d["linearity"]["residual_ppm_of_full_scale"])
    std::cout << fmt::format("  {:.2f}", v.get<double>());
  std::cout << "\n90° − angle between coils (y,z  z,x  x,y):";
  for (std::size_t p = 0; p < 3; ++p)
    std::cout << fmt::format("  {:.4f}° ± {:.4f}°",
                             d["orthogonality"]["non_orthogonality_deg"][p].get<double>(),
                             d["orthogonality"]["expanded_uncertainty_deg"][p].get<double>());
  std::cout << "\n";
  if (end.report_base)
    std::cout << "\nReport for the coil system, calibration " << end.number << ": "
              << *end.report_base << ".pdf (also .json, .md)\n";
  std::cout << "RESULT: CALIBRATED  coil calibration " << end.number << "\n";
  return kPassed;
}

int check_coil_system(const std::string& recipe, const std::optional<std::string>& config) {
  std::cout << recipe << ": "
            << app::coil_system_plan_text(app::load_coil_system_recipe(recipe),
                                          app::load_configuration(config));
  return kPassed;
}

void add_safe_command(CLI::App& app, Commands& commands) {
  auto a = std::make_shared<SafeArgs>();
  auto* c = app.add_subcommand(
      "safe", "Bring the coil system to its safe state (supplies at 0 A and off) and leave it");
  c->add_option("--config", a->config, "Bench configuration file (JSON)")->envname("BENCH_CONFIG");
  add_db_option(*c, a->db);
  c->add_option("--coil", a->coil, "Coil system (default: the configuration's, else sim)");
  commands.push_back({c, [a] { return safe(*a); }});

  auto k = std::make_shared<CalibrateArgs>();
  auto* cc = app.add_subcommand(
      "calibrate-coils",
      "Measure a supply cage's K and ambient field with its reference magnetometer");
  cc->add_option("--config", k->config, "Bench configuration file (JSON)")->envname("BENCH_CONFIG");
  add_db_option(*cc, k->db);
  cc->add_option("--max-current", k->sweep.max_current_A, "Each axis from -A to +A")
      ->capture_default_str();
  cc->add_option("--levels", k->sweep.levels, "Current levels per axis (at least 21)")
      ->capture_default_str();
  cc->add_option("--settle", k->sweep.settle_s, "Seconds waited at each level")
      ->capture_default_str();
  cc->add_option("--samples", k->sweep.samples, "Reference readings averaged per level")
      ->capture_default_str();
  cc->add_option("--out", k->out, "Also write the configuration's cage object to this JSON file");
  commands.push_back({cc, [k] { return calibrate(*k); }});

  auto t = std::make_shared<TraceArgs>();
  auto* ct = app.add_subcommand(
      "trace",
      "List every certificate that rests on a coil calibration or a reference certificate");
  ct->add_option("number", t->number,
                 "The coil calibration's or the reference's certificate number")
      ->required();
  add_db_option(*ct, t->db);
  ct->add_flag("--json", t->json, "The list as JSON");
  commands.push_back({ct, [t] { return trace(*t); }});
}

}  // namespace hb::cli
