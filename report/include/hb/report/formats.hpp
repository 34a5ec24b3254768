#pragma once
// The formats a report is rendered in, each once: its name on the command line and in the
// station's URLs, its file extension, the content type it is served with, and its renderer.
// The command line, the station and the report files all take their list from here.
#include <string>
#include <string_view>
#include <vector>

#include "hb/report/report.hpp"

namespace hb::report {

struct Format {
  std::string_view name;       // "pdf", "html", "md", "json"
  std::string_view extension;  // without the dot
  std::string_view content_type;
  bool binary = false;  // not text a terminal can show
  std::string (*render)(const Report& r) = nullptr;
};

// Every format: json, html, md, pdf.
const std::vector<Format>& formats();
// nullptr for an unknown name.
const Format* find_format(std::string_view name);
// "json, html, md, pdf", for messages and help.
std::string format_names();

}  // namespace hb::report
