#include "hb/report/formats.hpp"

namespace hb::report {

namespace {

// The calibration document as a person or a program reads it from a file: indented, with a
// final line break.
std::string render_json_text(const Report& r) { return render_json(r).dump(2) + "\n"; }

}  // namespace

const std::vector<Format>& formats() {
  static const std::vector<Format> kFormats = {
      {"json", "json", "application/json; charset=utf-8", false, &render_json_text},
      {"html", "html", "text/html; charset=utf-8", false, &render_html},
      {"md", "md", "text/markdown; charset=utf-8", false, &render_markdown},
      {"pdf", "pdf", "application/pdf", true, &render_pdf},
  };
  return kFormats;
}

const Format* find_format(std::string_view name) {
  for (const auto& f : formats())
    if (f.name == name) return &f;
  return nullptr;
}

std::string format_names() {
  std::string out;
  for (const auto& f : formats()) out += (out.empty() ? "" : ", ") + std::string(f.name);
  return out;
}

}  // namespace hb::report
