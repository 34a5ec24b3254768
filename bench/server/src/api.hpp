#pragma once
// What the API reads from the store: the history of runs, one run with its verdict, its
// validation table and its events, and its reports. Read on the HTTP thread through its own
// connection; SQLite's WAL lets it read beside the run that writes.
#include <cstdint>
#include <optional>
#include <string>

#include <nlohmann/json.hpp>

#include "hb/db/store.hpp"

namespace hb::server {

// Newest first. `serial`: that serial's runs; `search`: serials containing it (any case).
nlohmann::json run_list(db::Store& store, const std::optional<std::string>& serial,
                        const std::optional<std::string>& search, std::size_t limit);

// The run with `status`, `passed` (null unless completed and fitted), `reason`, its
// validation, the models compared, its events and the links to its reports (`has_pdf`: a
// PDF of it was written, so it is linked too).
std::optional<nlohmann::json> run_detail(db::Store& store, int64_t run_id, bool has_pdf);

struct RenderedReport {
  std::string content_type;
  std::string body;
};
// The report of a run's primary model in `format` (json, html, md), rendered from the store
// as `bench report` does; nullopt when the run has no fit to report.
std::optional<RenderedReport> render_report(db::Store& store, int64_t run_id,
                                            const std::string& format);

}  // namespace hb::server
