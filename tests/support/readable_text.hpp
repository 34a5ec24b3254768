#pragma once
// A report as its readers see it, in every format of the registry: the PDF's text through
// pdftotext (poppler-utils), the others as they are. For checks of what a page says.
#include <gtest/gtest.h>

#include <cctype>
#include <cstdlib>
#include <fstream>
#include <map>
#include <sstream>
#include <string>

#include "hb/report/formats.hpp"
#include "hb/report/report.hpp"

namespace hb::test {

// Format name -> its text. The PDF and its text are written to `prefix`.pdf and .txt.
inline std::map<std::string, std::string> readable_text(const report::Report& r,
                                                        const std::string& prefix) {
  std::map<std::string, std::string> out;
  for (const auto& f : report::formats()) {
    std::string bytes = f.render(r);
    if (f.name == "pdf") {
      const std::string pdf = prefix + ".pdf", txt = prefix + ".txt";
      std::ofstream(pdf, std::ios::binary) << bytes;
      EXPECT_EQ(std::system(("pdftotext '" + pdf + "' '" + txt + "'").c_str()), 0)
          << "pdftotext (Debian package poppler-utils)";
      std::ifstream in(txt);
      std::stringstream s;
      s << in.rdbuf();
      bytes = s.str();
    }
    out[std::string(f.name)] = bytes;
  }
  return out;
}

// Whether `text` holds "nan" or "inf" as a word of its own (any case), as printf prints a
// figure it could not compute.
inline bool says_nan(const std::string& text) {
  auto word_at = [&](std::size_t at, std::size_t n) {
    const bool before = at == 0 || !std::isalnum(static_cast<unsigned char>(text[at - 1]));
    const bool after =
        at + n >= text.size() || !std::isalnum(static_cast<unsigned char>(text[at + n]));
    return before && after;
  };
  std::string lower(text);
  for (char& c : lower) c = static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
  for (const char* w : {"nan", "inf"})
    for (auto at = lower.find(w); at != std::string::npos; at = lower.find(w, at + 1))
      if (word_at(at, 3)) return true;
  return false;
}

}  // namespace hb::test
