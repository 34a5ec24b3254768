#pragma once
// The coil system's calibration as a stored, numbered result (docs/cage.md): the recipe
// `recipes/coil-system.json` run by `bench run`, its sweep and fit stored with the run, its
// certificate; the DUT runs that set their fields through it (`station.coil_calibration`);
// and the certificates that rest on a standard (`bench trace`).
#include <cstdint>
#include <iosfwd>
#include <optional>
#include <string>
#include <vector>

#include "hb/app/coil_system.hpp"
#include "hb/app/configuration.hpp"
#include "hb/app/instrument_factory.hpp"
#include "hb/common/json_reader.hpp"
#include "hb/common/run_words.hpp"
#include "hb/db/store.hpp"

namespace hb::app {

// {"recipe", "format_version": 1, "kind": "coil-system", "description", "sweep":
// {"max_current_A", "levels", "settle_s", "samples"}, "valid_days"}
struct CoilSystemRecipe {
  std::string path, text, name, description;
  CoilSweepOptions sweep;
  int valid_days = 365;  // the calibration is due this many days after it was made at most
};

// True for a file whose top-level "kind" is "coil-system"; false for anything else, a file
// that does not parse included (the DUT recipe loader then says why).
bool is_coil_system_recipe(const std::string& path);
bool is_coil_system_recipe_text(const std::string& text);
CoilSystemRecipe load_coil_system_recipe(const std::string& path);  // InputError
// `bench check`: the plan in words and its lab time, from the cage's ramp.
std::string coil_system_plan_text(const CoilSystemRecipe& recipe, const Configuration& config);

struct CoilRun {
  Configuration config;
  InstrumentOptions instruments;
  std::string operator_name;
  std::string db_path;
  std::string report_dir;  // empty: no report files
};

struct CoilRunEnd {
  int64_t run_id = 0;
  common::RunStatus status = common::RunStatus::running;
  std::string reason;
  std::string number;        // the calibration's, once completed
  common::Json coil_system;  // the document, number included
  std::optional<std::string> report_base;
};

// Takes the bench lease, stores the run, sweeps, fits, stores the points and the calibration,
// numbers it and writes its certificate (PDF, JSON, Markdown). The configuration must name a
// supply cage, a reference magnetometer and the reference's certificate (not past due).
// InputError for what can be refused before anything moves; an instrument fault ends the run
// failed (stored) and is rethrown as instruments::InstrumentError.
CoilRunEnd run_coil_system_recipe(const CoilSystemRecipe& recipe, const CoilRun& run,
                                  std::ostream* out, std::ostream* err);

// A DUT run's configuration with the coil calibration its station names: the cage's K and
// B_ambient from it, and the budget's coil terms (coil constant, orthogonality, residual
// field) its standard uncertainties. Nothing when the station names none. InputError for a
// calibration this database does not hold, of another station, or due before `date_iso`.
void apply_coil_calibration(db::Store& store, Configuration& config, const std::string& date_iso);
// What a run's results rest on, for `bench trace`: its coil calibration and the reference
// certificate (the coil calibration's, else the reference magnetometer's or the station
// reference's).
void record_traceability(db::Store& store, int64_t run_id, const Configuration& config);

// The certificate of run `run_id` in `format` ("pdf", "json" or "md") when the run is a
// coil-system calibration of the bench database `db_path`; nothing for any other run or store.
// InputError for another format.
std::optional<std::string> coil_system_report(const std::string& db_path, int64_t run_id,
                                              const std::string& format);

struct TracedCertificate {
  std::string number;
  int64_t run_id = 0;
  std::string serial;
  std::string recipe;
  std::string issued_at;
  std::string via;
};
// Every certificate resting on `number` (a coil calibration or a reference certificate) in the
// bench database `db_path` (what each run recorded when it started), or in the fleet's central
// store `postgresql://…` (from the configuration each run stored). NotFoundError for a
// database that does not exist.
std::vector<TracedCertificate> trace_certificates(const std::string& db_path,
                                                  const std::string& number);

}  // namespace hb::app
