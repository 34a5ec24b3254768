#pragma once
// Plots drawn with Cairo and Pango: one drawing code for the PDF certificate (vector), the
// HTML report (SVG) and pictures (PNG), so every format shows the same figure. Internal to
// the bench library.
#include <cairo.h>

#include <array>
#include <optional>
#include <string>
#include <vector>

namespace hb::report::figures {

using Colour = std::array<double, 3>;  // RGB, 0..1

// The three axes of a vector, the same in every figure: x red, y green, z blue.
inline constexpr std::array<Colour, 3> kAxisColours{
    {{0.75, 0.22, 0.17}, {0.15, 0.55, 0.25}, {0.17, 0.40, 0.73}}};
inline constexpr Colour kGrey{0.35, 0.35, 0.35};
inline constexpr Colour kLimit{0.70, 0.0, 0.13};

struct Series {
  enum class Style { points, line, band };
  std::string label;  // in the legend; empty: not listed
  Colour colour = kGrey;
  Style style = Style::points;
  std::vector<double> x, y;
  // points: ± error bars (empty: none); band: the band is y ± err around the line y.
  std::vector<double> err;
};

struct HorizontalLine {
  double y = 0.0;
  std::string label;
  Colour colour = kGrey;
  bool dashed = true;
};

struct Axis {
  std::string label;     // with its unit: "B_x (nT)"
  bool integer = false;  // counts (sessions, vectors, runs): whole-number ticks only
};

struct Plot {
  std::string title;
  Axis x, y;
  std::vector<Series> series;
  std::vector<HorizontalLine> lines;
};

// Tick values at 1, 2 or 5 times a power of ten covering [lo, hi], at most about `target`.
std::vector<double> nice_ticks(double lo, double hi, int target = 6, bool integer = false);
// A tick's label with no more digits than the step between ticks needs.
std::string tick_label(double value, double step);

// Draws the plot into the rectangle (x, y, w, h) of `cr`, in points.
void draw(cairo_t* cr, const Plot& plot, double x, double y, double w, double h);

// The plot alone, `w` × `h` points.
std::string to_svg(const Plot& plot, double w, double h);
std::string to_png(const Plot& plot, double w, double h, double scale = 2.0);

// Text through Pango (the same fonts in every format): a layout of `markup`-free text in a
// box `width` points wide, drawn at (x, y); returns its height in points.
double text_height(cairo_t* cr, const std::string& text, const std::string& font, double width);
double draw_text(cairo_t* cr, const std::string& text, const std::string& font, double x, double y,
                 double width, const Colour& colour = {0, 0, 0}, bool centred = false);

}  // namespace hb::report::figures
