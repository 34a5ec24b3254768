#pragma once
// Where a run's reports go and what its certificate is numbered: the application's side of
// the reports, which render bytes and never touch a file.
#include <string>

#include "hb/analysis/station_profile.hpp"
#include "hb/db/records.hpp"
#include "hb/report/render_thread.hpp"
#include "hb/report/report.hpp"

namespace hb::app {

// The prefix of a run's certificate number (docs/reports.md "Certificate numbers"): a
// configured station's id, the year and the file's book; an unnamed bench's generated
// station id and the year, which is already unique to its file. "SIM-" first for a simulated
// run (report::simulated_run), whose numbers count in a series of their own.
std::string certificate_prefix(const analysis::StationProfile& station, const db::RunRecord& run,
                               const std::string& book, bool simulated);

// <dir>/<serial>/<serial>_<YYYYMMDD>_<first 8 of the run's UUID>: the reports' path without
// the extension.
std::string report_file_base(const report::Report& r, const std::string& dir);
// Writes the report in every format at report_file_base(); a file that exists already is
// never overwritten (InputError). Returns the path without the extension. `ahead`, when
// given, renders its format meanwhile; the files are the same either way.
std::string write_report_files(const report::Report& r, const std::string& dir,
                               report::RenderThread* ahead = nullptr);

}  // namespace hb::app
