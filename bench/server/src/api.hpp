#pragma once
// What the API reads from the store: the history of runs, one run with its verdict, its
// validation table and its events, and its reports. Read on the HTTP thread through its own
// connection; SQLite's WAL lets it read beside the run that writes.
#include <cstdint>
#include <optional>
#include <string>

#include <nlohmann/json.hpp>

#include "hb/db/reader.hpp"

namespace hb::server {

// Newest first. `serial`: that serial's runs; `search`: serials containing it (any case).
nlohmann::json run_list(db::RunReader& store, const std::optional<std::string>& serial,
                        const std::optional<std::string>& search, std::size_t limit);

// The run with `status`, `passed` (null unless completed and fitted), `reason`, its
// certificate number (null without one), its validation, the models compared, its step list
// (every planned step with its state and what it measured against its limits), its events and
// the links to its reports in every format (rendered from the store on request, so a run made
// by `bench run` has them too).
std::optional<nlohmann::json> run_detail(db::RunReader& store, int64_t run_id);

struct RenderedReport {
  std::string content_type;
  std::string body;
  std::string file_name;  // as `bench run` names the file: <serial>_<date>_<uuid8>.<format>
};
// The report of a run's primary model in `format` (json, html, md, pdf), rendered from the
// store as `bench report` does; nullopt when the run has no fit to report.
std::optional<RenderedReport> render_report(db::RunReader& store, int64_t run_id,
                                            const std::string& format);

}  // namespace hb::server
