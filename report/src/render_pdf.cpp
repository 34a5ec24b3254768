// The report as a PDF, drawn by the program itself with Cairo and Pango: for a completed
// calibration, the certificate a lab signs (identity, item, dates, people, method, reference
// and conditions, results with their uncertainties, conformity, figures, signature lines,
// "page x of y"). The figures are the HTML report's, from the same drawing code.
#include <cairo-pdf.h>

#include <cctype>
#include <functional>
#include <memory>
#include <optional>
#include <stdexcept>

#include <fmt/format.h>

#include "figures/report_figures.hpp"
#include "hb/report/report.hpp"
#include "hb/report/verdict.hpp"
#include "numbers.hpp"
#include "pdf_document.hpp"
#include "wording.hpp"

namespace hb::report {

namespace {

using figures::Colour;

constexpr double kPageW = 595.28, kPageH = 841.89;  // A4 in points
constexpr double kMargin = 42.0;
constexpr double kContentW = kPageW - 2 * kMargin;
constexpr double kFooterH = 22.0;
constexpr const char* kBody = "DejaVu Sans 8.5";
// Notes and captions: 8 pt, the smallest size a certificate's reader is asked to read.
constexpr const char* kSmall = "DejaVu Sans 8";
constexpr const char* kBold = "DejaVu Sans Bold 8.5";
constexpr const char* kHeading = "DejaVu Sans Bold 11";
constexpr const char* kTitle = "DejaVu Sans Bold 15";
constexpr Colour kPassColour{0.12, 0.48, 0.20}, kFailColour{0.69, 0.0, 0.13},
    kConditionalColour{0.63, 0.36, 0.0}, kNoneColour{0.4, 0.4, 0.4}, kBlack{0, 0, 0},
    kDim{0.3, 0.3, 0.3};

// A piece of the document that is never split across pages. A heading keeps with the block
// after it: it is never left alone at the foot of a page.
struct Block {
  std::function<double(cairo_t*)> height;
  std::function<void(cairo_t*, double y)> draw;
  bool keep_with_next = false;
};

Block text_block(std::string text, std::string font, Colour colour = kBlack, double after = 4.0) {
  return {[=](cairo_t* cr) { return figures::text_height(cr, text, font, kContentW) + after; },
          [=](cairo_t* cr, double y) {
            figures::draw_text(cr, text, font, kMargin, y, kContentW, colour);
          }};
}

Block heading(std::string text) {
  Block b = text_block(std::move(text), kHeading, kBlack, 5.0);
  b.keep_with_next = true;
  return b;
}

Block subheading(std::string text) {
  Block b = text_block(std::move(text), kBold, kBlack, 3.0);
  b.keep_with_next = true;
  return b;
}

Block banner(std::string word, Colour colour) {
  return {[](cairo_t*) { return 46.0; },
          [=](cairo_t* cr, double y) {
            cairo_set_source_rgb(cr, colour[0], colour[1], colour[2]);
            cairo_rectangle(cr, kMargin, y, kContentW, 38.0);
            cairo_fill(cr);
            figures::draw_text(cr, word, "DejaVu Sans Bold 26", kMargin, y + 2.0, kContentW,
                               {1, 1, 1}, true);
          }};
}

// Columns as fractions of the content width; the first row is the header (bold, shaded).
// The row heights are measured once, when the table is paginated, and drawn with: every cell's
// text is laid out twice (measured, drawn), not four times.
Block table(std::vector<double> widths, std::vector<std::vector<std::string>> rows,
            bool header = true, double after = 8.0) {
  auto measured = std::make_shared<std::optional<std::vector<double>>>();
  auto row_heights = [=](cairo_t* cr) -> const std::vector<double>& {
    if (*measured) return **measured;
    std::vector<double> hs;
    for (std::size_t r = 0; r < rows.size(); ++r) {
      double h = 0.0;
      for (std::size_t c = 0; c < rows[r].size() && c < widths.size(); ++c)
        h = std::max(h, figures::text_height(cr, rows[r][c], header && r == 0 ? kBold : kBody,
                                             widths[c] * kContentW - 6.0));
      hs.push_back(h + 4.0);
    }
    return measured->emplace(std::move(hs));
  };
  return {[=](cairo_t* cr) {
            double h = after;
            for (double r : row_heights(cr)) h += r;
            return h;
          },
          [=](cairo_t* cr, double y) {
            const auto& hs = row_heights(cr);
            double ty = y;
            for (std::size_t r = 0; r < rows.size(); ++r) {
              double tx = kMargin;
              if (header && r == 0) {
                cairo_set_source_rgb(cr, 0.93, 0.93, 0.93);
                cairo_rectangle(cr, kMargin, ty, kContentW, hs[r]);
                cairo_fill(cr);
              }
              for (std::size_t c = 0; c < rows[r].size() && c < widths.size(); ++c) {
                const double cw = widths[c] * kContentW;
                figures::draw_text(cr, rows[r][c], header && r == 0 ? kBold : kBody, tx + 3.0,
                                   ty + 2.0, cw - 6.0);
                cairo_set_source_rgb(cr, 0.7, 0.7, 0.7);
                cairo_set_line_width(cr, 0.5);
                cairo_rectangle(cr, tx, ty, cw, hs[r]);
                cairo_stroke(cr);
                tx += cw;
              }
              ty += hs[r];
            }
          }};
}

// Plots side by side, `per_row` to a row of the content width.
Block figure_row(std::vector<figures::Figure> figs, std::size_t per_row, double height) {
  return {[=](cairo_t* cr) {
            double caption = 0.0;
            const double w = kContentW / static_cast<double>(per_row);
            for (const auto& f : figs)
              caption = std::max(caption, figures::text_height(cr, f.caption, kSmall, w - 8.0));
            return height + caption + 10.0;
          },
          [=](cairo_t* cr, double y) {
            const double w = kContentW / static_cast<double>(per_row);
            for (std::size_t k = 0; k < figs.size(); ++k) {
              const double x = kMargin + w * static_cast<double>(k);
              figures::draw(cr, figs[k].plot, x, y, w - 6.0, height);
              figures::draw_text(cr, figs[k].caption, kSmall, x + 2.0, y + height + 2.0, w - 8.0,
                                 kDim);
            }
          }};
}

using numbers::num;
using numbers::vec;

std::string verdict(const Report& r) {
  return std::string(verdict_word(r.validation ? decision_verdict(r.validation->figures.decision)
                                               : Verdict::not_validated));
}

Colour verdict_colour(const Report& r) {
  if (!r.validation) return kNoneColour;
  switch (r.validation->figures.decision) {
    case analysis::Decision::pass:
      return kPassColour;
    case analysis::Decision::fail:
      return kFailColour;
    default:
      return kConditionalColour;
  }
}

// A document's head: the laboratory on the left; what the document is, in capitals, and its
// number on the right.
Block title_block(const std::string& lab, std::string kind, const std::string& number) {
  for (char& c : kind) c = static_cast<char>(std::toupper(static_cast<unsigned char>(c)));
  return {[=](cairo_t* cr) {
            return std::max(figures::text_height(cr, lab, kBody, kContentW * 0.55), 34.0) + 8.0;
          },
          [=](cairo_t* cr, double y) {
            figures::draw_text(cr, lab, kBody, kMargin, y, kContentW * 0.55);
            figures::draw_text(cr, kind, kTitle, kMargin + kContentW * 0.45, y, kContentW * 0.55,
                               kBlack, false);
            figures::draw_text(cr, number, kHeading, kMargin + kContentW * 0.45, y + 20.0,
                               kContentW * 0.55);
          }};
}

std::vector<Block> header_blocks(const Report& r) {
  std::vector<Block> out;
  const analysis::StationProfile& st = r.station;
  std::string lab = st.lab.name.empty() ? "Laboratory: not configured (station.lab)" : st.lab.name;
  if (!st.lab.address.empty()) lab += "\n" + st.lab.address;
  if (!st.lab.accreditation_id.empty()) lab += "\nAccreditation " + st.lab.accreditation_id;
  const std::string kind = wording::title(r);
  const std::string number = r.certificate ? "No. " + r.certificate->number : "no certificate";
  out.push_back(title_block(lab, kind, number));
  out.push_back(banner(verdict(r), verdict_colour(r)));
  return out;
}

Block facts(const Report& r) {
  std::vector<std::vector<std::string>> rows;
  for (const auto& row : wording::certificate_rows(r)) rows.push_back({row.label, row.value});
  return table({0.27, 0.73}, rows, false);
}

std::vector<Block> results(const Report& r) {
  const analysis::FitSummary& p = r.parameters;
  std::vector<Block> out;
  out.push_back(heading("Results"));
  out.push_back(table({0.28, 0.24, 0.24, 0.24}, wording::results_table(r)));
  if (const auto coverage = wording::coverage_text(p); !coverage.empty())
    out.push_back(text_block(coverage, kSmall, kDim));
  if (const auto cross = wording::cross_terms_table(r); !cross.empty()) {
    out.push_back(
        subheading("Cross terms b_ij: the shift of output i while axis j carries a "
                   "field (b_i is their sum over j)"));
    out.push_back(table({0.28, 0.24, 0.24, 0.24}, cross));
  }
  if (const auto rep = wording::repeatability_text(p); !rep.empty())
    out.push_back(text_block(rep, kBody, kBlack, 8.0));
  if (const auto d = wording::decomposition_table(r); !d.empty()) {
    out.push_back(subheading("A as scale, non-orthogonality and misalignment"));
    out.push_back(table({0.28, 0.24, 0.24, 0.24}, d));
  }
  if (const auto u = wording::reading_uncertainty_text(r); !u.empty()) {
    out.push_back(subheading("Uncertainty of a corrected reading"));
    out.push_back(text_block(u, kBody, kBlack, 8.0));
  }
  return out;
}

std::vector<Block> validation(const Report& r) {
  std::vector<Block> out;
  if (!r.validation) return out;
  const analysis::Validation& v = *r.validation;
  out.push_back(heading(fmt::format("Validation (paper Table 1), limit {:g} nT per axis",
                                    v.figures.limit_per_axis_nT)));
  std::vector<std::vector<std::string>> rows{
      {"applied (nT)", "corrected (nT)", "error (nT)", "U (nT)", "decision"}};
  for (const auto& x : v.vectors)
    rows.push_back({wording::applied_text(x), vec(x.corrected_nT, 1), vec(x.error_nT, 1),
                    x.U_nT ? vec(*x.U_nT, 1) : "-",
                    std::string(verdict_word(
                        decision_verdict(x.decision.value_or(analysis::Decision::fail))))});
  out.push_back(table({0.18, 0.24, 0.19, 0.16, 0.23}, rows));
  out.push_back(text_block(
      fmt::format("Largest per-axis error {} nT; mean error modulus {} nT; largest {} nT.",
                  num(v.figures.max_axis_error_nT, 1), num(v.figures.mean_modulus_nT, 1),
                  num(v.figures.max_modulus_nT, 1)),
      kBody));
  out.push_back(text_block("Statement of conformity: " + conformity_statement(r), kBold));
  out.push_back(text_block(decision_rule_text(r), kSmall, kDim, 8.0));
  return out;
}

std::vector<Block> diagnostics(const Report& r) {
  std::vector<Block> out;
  if (r.parameters.diagnostics.empty()) return out;
  out.push_back(heading("Diagnostics"));
  for (const auto& d : r.parameters.diagnostics)
    out.push_back(text_block("• " + wording::diagnostic_text(d), kBody));
  return out;
}

std::vector<Block> comparison(const Report& r) {
  std::vector<Block> out;
  if (r.comparison.size() < 2) return out;
  out.push_back(heading("Models compared"));
  out.push_back(table({0.28, 0.18, 0.18, 0.22, 0.14}, wording::comparison_table(r)));
  out.push_back(text_block(wording::model_comparison_text(r), kSmall, kDim, 8.0));
  return out;
}

std::vector<Block> figure_blocks(const Report& r) {
  std::vector<Block> out;
  const auto figs = figures::report_figures(r);
  if (figs.empty()) return out;
  out.push_back(heading("Figures"));
  // Each group on rows of three (the validation figure alone, wider).
  std::vector<figures::Figure> row;
  std::string group;
  auto flush = [&] {
    if (row.empty()) return;
    const bool wide = group == "validation";
    out.push_back(figure_row(row, wide ? 1 : 3, wide ? 190.0 : 130.0));
    row.clear();
  };
  for (const auto& f : figs) {
    if (f.group != group || row.size() == 3) flush();
    group = f.group;
    row.push_back(f);
  }
  flush();
  return out;
}

std::vector<Block> history(const Report& r) {
  std::vector<Block> out;
  if (r.history.empty()) return out;
  out.push_back(heading("History of this serial"));
  out.push_back(
      text_block("Its latest calibrations with this model. Drift: the change from the calibration "
                 "before, in units of the uncertainty of that change, the largest over the axes.",
                 kSmall, kDim));
  std::vector<std::vector<std::string>> rows{
      {"run", "started", "certificate", "verdict", "drift B0", "drift b", "drift A"}};
  for (const auto& h : r.history) {
    auto drift = [&](auto get) {
      return h.drift_in_U ? num(get(*h.drift_in_U).cwiseAbs().maxCoeff(), 2) : "-";
    };
    rows.push_back({std::to_string(h.run), h.started.substr(0, 19), h.certificate.value_or("-"),
                    h.decision ? std::string(verdict_word(decision_verdict(*h.decision))) : "-",
                    drift([](const analysis::ParameterFigures& d) { return d.B0_nT; }),
                    drift([](const analysis::ParameterFigures& d) { return d.b_nT; }),
                    drift([](const analysis::ParameterFigures& d) { return d.A; })});
  }
  out.push_back(table({0.07, 0.22, 0.21, 0.1, 0.13, 0.13, 0.14}, rows));
  return out;
}

Block signatures(const Report& r) {
  const std::string performed = "Performed by: " + r.run.operator_name;
  return {[](cairo_t*) { return 70.0; },
          [=](cairo_t* cr, double y) {
            const double w = (kContentW - 30.0) / 2;
            for (int k = 0; k < 2; ++k) {
              const double x = kMargin + k * (w + 30.0);
              cairo_set_source_rgb(cr, 0, 0, 0);
              cairo_set_line_width(cr, 0.6);
              cairo_move_to(cr, x, y + 36.0);
              cairo_line_to(cr, x + w, y + 36.0);
              cairo_stroke(cr);
              figures::draw_text(cr, k == 0 ? performed : "Approved by:", kBody, x, y + 39.0, w);
              figures::draw_text(cr, "date, signature", kSmall, x, y + 51.0, w, kDim);
            }
          }};
}

std::vector<Block> document(const Report& r) {
  std::vector<Block> blocks = header_blocks(r);
  if (r.simulated)
    blocks.push_back(text_block(wording::simulated_notice(), kBold, kFailColour, 8.0));
  if (const std::string notice = wording::status_notice(r); !notice.empty())
    blocks.push_back(text_block(notice, kBold, {0.63, 0.36, 0.0}, 8.0));
  blocks.push_back(facts(r));
  for (auto& b : results(r)) blocks.push_back(std::move(b));
  for (auto& b : validation(r)) blocks.push_back(std::move(b));
  for (auto& b : comparison(r)) blocks.push_back(std::move(b));
  for (auto& b : diagnostics(r)) blocks.push_back(std::move(b));
  if (r.certificate) {
    blocks.push_back(signatures(r));
    blocks.push_back(text_block(
        "This certificate may be reproduced only in full. The results relate only to the item "
        "calibrated, at the time of its calibration.",
        kSmall, kDim));
  }
  for (auto& b : figure_blocks(r)) blocks.push_back(std::move(b));
  for (auto& b : history(r)) blocks.push_back(std::move(b));
  return blocks;
}

// The page each block goes on: a block that does not fit what is left starts a new page.
// `heights`: each block's, measured once here for the drawing too.
std::vector<int> paginate(cairo_t* cr, const std::vector<Block>& blocks,
                          std::vector<double>& heights) {
  std::vector<int> page_of;
  int page = 0;
  double y = kMargin;
  const double bottom = kPageH - kMargin - kFooterH;
  for (const auto& b : blocks) heights.push_back(b.height(cr));
  for (std::size_t k = 0; k < blocks.size(); ++k) {
    const double h = heights[k];
    // A heading needs room for itself and what it heads (a chain of them, for that matter).
    double needed = h;
    for (std::size_t n = k; n + 1 < blocks.size() && blocks[n].keep_with_next; ++n)
      needed += heights[n + 1];
    if (y + needed > bottom && y > kMargin) {
      ++page;
      y = kMargin;
    }
    page_of.push_back(page);
    y += h;
  }
  return page_of;
}

// A simulated run's mark on a page, drawn before its content: the word across the page, faint
// enough to read through, and a line in the top margin that says what it means.
void simulated_marks(cairo_t* cr) {
  cairo_save(cr);
  cairo_translate(cr, kPageW / 2, kPageH / 2);
  cairo_rotate(cr, -0.55);
  figures::draw_text(cr, wording::kSimulated, "DejaVu Sans Bold 96", -kPageW, -60.0, 2 * kPageW,
                     {0.98, 0.90, 0.91}, true);
  cairo_restore(cr);
  figures::draw_text(cr,
                     std::string(wording::kSimulated) +
                         " · made on the simulated bench, no calibration of a real sensor",
                     "DejaVu Sans Bold 9", kMargin, 18.0, kContentW, kFailColour, true);
}

// A draft's or a superseded certificate's word across the upper page, where the simulated
// mark is not, and its line in the top margin.
void status_marks(cairo_t* cr, const std::string& mark) {
  cairo_save(cr);
  cairo_translate(cr, kPageW / 2, kPageH * 0.3);
  cairo_rotate(cr, -0.55);
  figures::draw_text(cr, mark, "DejaVu Sans Bold 110", -kPageW, -70.0, 2 * kPageW,
                     {0.97, 0.92, 0.85}, true);
  cairo_restore(cr);
  figures::draw_text(cr, mark + " · not a valid certificate", "DejaVu Sans Bold 9", kMargin, 30.0,
                     kContentW, {0.63, 0.36, 0.0}, true);
}

cairo_status_t append(void* closure, const unsigned char* data, unsigned int length) {
  static_cast<std::string*>(closure)->append(reinterpret_cast<const char*>(data), length);
  return CAIRO_STATUS_SUCCESS;
}

// The PDF's metadata, what every page carries besides its blocks, and its footer line.
struct Pages {
  std::string title, creator, author;
  std::function<void(cairo_t*)> marks;
  std::function<std::string(int page, int pages)> footer;
};

// Lays the blocks out on A4 pages, each with its marks and footer, and returns the PDF.
std::string write_pages(const std::vector<Block>& blocks, const Pages& p) {
  std::string out;
  cairo_surface_t* surface = cairo_pdf_surface_create_for_stream(append, &out, kPageW, kPageH);
  cairo_pdf_surface_set_metadata(surface, CAIRO_PDF_METADATA_TITLE, p.title.c_str());
  cairo_pdf_surface_set_metadata(surface, CAIRO_PDF_METADATA_CREATOR, p.creator.c_str());
  if (!p.author.empty())
    cairo_pdf_surface_set_metadata(surface, CAIRO_PDF_METADATA_AUTHOR, p.author.c_str());
  cairo_t* cr = cairo_create(surface);
  std::vector<double> heights;
  const auto page_of = paginate(cr, blocks, heights);
  const int pages = page_of.empty() ? 1 : page_of.back() + 1;
  std::size_t k = 0;
  for (int page = 0; page < pages; ++page) {
    if (p.marks) p.marks(cr);
    double y = kMargin;
    for (; k < blocks.size() && page_of[k] == page; ++k) {
      blocks[k].draw(cr, y);
      y += heights[k];
    }
    figures::draw_text(cr, p.footer(page, pages), kSmall, kMargin, kPageH - kMargin - 8.0,
                       kContentW, kDim, true);
    cairo_show_page(cr);
  }
  cairo_destroy(cr);
  cairo_surface_finish(surface);
  const cairo_status_t status = cairo_surface_status(surface);
  cairo_surface_destroy(surface);
  if (status != CAIRO_STATUS_SUCCESS)
    throw std::runtime_error(std::string("PDF: ") + cairo_status_to_string(status));
  return out;
}

}  // namespace

std::string render_pdf(const Report& r) {
  Pages p;
  p.title = (r.simulated ? std::string(wording::kSimulated) + " " : "") +
            (r.certificate ? "Calibration certificate " + r.certificate->number
                           : "Report of run " + std::to_string(r.run.id)) +
            ", sensor " + r.serial;
  p.creator = "helmholtz-bench " + r.run.software_version;
  p.author = r.station.lab.name;
  const std::string id =
      r.certificate ? "Certificate " + r.certificate->number : "Run " + std::to_string(r.run.id);
  const std::string mark = wording::status_mark(r);
  p.marks = [&](cairo_t* cr) {
    if (r.simulated) simulated_marks(cr);
    if (!mark.empty()) status_marks(cr, mark);
  };
  p.footer = [&](int page, int pages) {
    return fmt::format("{}{}{} · sensor {} · page {} of {}",
                       r.simulated ? std::string(wording::kSimulated) + " · " : "",
                       mark.empty() ? "" : mark + " · ", id, r.serial, page + 1, pages);
  };
  return write_pages(document(r), p);
}

}  // namespace hb::report

namespace hb::report {

namespace {

std::vector<Block> plain_document(const PdfDocument& d) {
  std::vector<Block> out;
  out.push_back(title_block(d.lab, d.kind, d.number));
  out.push_back(banner(d.banner, d.banner_ok ? kPassColour : kFailColour));
  if (d.simulated) out.push_back(text_block(wording::simulated_notice(), kBold, kFailColour, 8.0));
  out.push_back(table({0.27, 0.73}, d.facts, false));
  for (const auto& s : d.sections) {
    out.push_back(heading(s.heading));
    if (!s.text.empty()) out.push_back(text_block(s.text, kBody));
    if (!s.rows.empty()) out.push_back(table(s.widths, s.rows, true, s.note.empty() ? 8.0 : 2.0));
    if (!s.note.empty()) out.push_back(text_block(s.note, kSmall, kDim, 8.0));
  }
  if (!d.performed_by.empty()) {
    Report r;
    r.run.operator_name = d.performed_by;
    out.push_back(signatures(r));
    out.push_back(text_block(
        "This certificate may be reproduced only in full. The results relate only to the item "
        "calibrated, at the time of its calibration.",
        kSmall, kDim));
  }
  return out;
}

}  // namespace

std::string render_pdf_document(const PdfDocument& d) {
  Pages p;
  p.title = d.title;
  p.creator = d.creator;
  p.author = d.author;
  if (d.simulated) p.marks = simulated_marks;
  p.footer = [&](int page, int pages) {
    return fmt::format("{}{} · page {} of {}",
                       d.simulated ? std::string(wording::kSimulated) + " · " : "", d.footer,
                       page + 1, pages);
  };
  return write_pages(plain_document(d), p);
}

}  // namespace hb::report
