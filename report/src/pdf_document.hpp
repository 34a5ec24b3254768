#pragma once
// A certificate laid out like the run's (render_pdf.cpp) from plain parts, for a document that
// is not a sensor's report: the coil system's calibration. Internal to the reports.
#include <string>
#include <vector>

namespace hb::report {

struct PdfSection {
  std::string heading;
  std::string text;                            // a paragraph under the heading; may be empty
  std::vector<double> widths;                  // the table's columns, fractions of the width
  std::vector<std::vector<std::string>> rows;  // the first is the header
  std::string note;                            // small print under the table
};

struct PdfDocument {
  std::string lab;     // top left: name, address, accreditation
  std::string kind;    // top right, in capitals
  std::string number;  // under it
  std::string banner;  // the word in the coloured band
  bool banner_ok = true;
  std::vector<std::vector<std::string>> facts;  // label, value
  std::vector<PdfSection> sections;
  std::string performed_by;  // the signature lines, when not empty
  bool simulated = false;
  std::string title, creator, author;  // the file's metadata
  std::string footer;                  // before "page x of y"
};

std::string render_pdf_document(const PdfDocument& d);

}  // namespace hb::report
