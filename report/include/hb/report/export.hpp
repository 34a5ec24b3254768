#pragma once
// A stored run's data for other programs: samples, steps, validation vectors or fits, as
// RFC 4180 CSV (UTF-8, a header row, units in the column names) or JSON.
#include <string>

#include "hb/db/reader.hpp"

namespace hb::report {

enum class ExportWhat { samples, steps, validation, fits };
enum class ExportFormat { csv, json };

// NotFoundError for an unknown run.
std::string export_run(db::RunReader& store, int64_t run_id, ExportWhat what, ExportFormat format);

}  // namespace hb::report
