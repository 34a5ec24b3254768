#include "plot.hpp"

#include <cairo-svg.h>
#include <pango/pangocairo.h>

#include <algorithm>
#include <cmath>
#include <limits>
#include <memory>
#include <stdexcept>
#include <string>
#include <string_view>
#include <unordered_map>

#include <fmt/format.h>

namespace hb::report::figures {

namespace {

constexpr const char* kTitleFont = "DejaVu Sans Bold 8.5";
constexpr const char* kLabelFont = "DejaVu Sans 7.5";
constexpr const char* kTickFont = "DejaVu Sans 6.5";

// Laying text out (itemising and shaping it) is most of what a page or a figure costs, and
// the same strings come back: a block is measured and then drawn, tick labels are measured to
// choose the ticks and then drawn, figures repeat their legends. So every surface keeps its
// laid-out texts, in user data that dies with the surface, together with one Pango context
// per transformation (Pango lays text out for the device, so a scaled surface needs its own).
// A surface is drawn by one thread, so the cache needs no lock.
class LayoutCache {
 public:
  ~LayoutCache() {
    for (auto& [k, l] : layouts_) g_object_unref(l);
    for (auto& [k, c] : contexts_) g_object_unref(c);
  }

  static LayoutCache& of(cairo_t* cr) {
    static const cairo_user_data_key_t key{};
    cairo_surface_t* surface = cairo_get_target(cr);
    if (auto* c = static_cast<LayoutCache*>(cairo_surface_get_user_data(surface, &key))) return *c;
    auto* c = new LayoutCache;
    if (cairo_surface_set_user_data(surface, &key, c, [](void* p) {
          delete static_cast<LayoutCache*>(p);
        }) != CAIRO_STATUS_SUCCESS) {
      delete c;
      throw std::runtime_error("cannot attach text layouts to a drawing surface: out of memory");
    }
    return *c;
  }

  // In points (Cairo's user units on every surface we draw), wrapped at `width` points when
  // width > 0. Borrowed: it lives as long as the surface.
  PangoLayout* layout(cairo_t* cr, const std::string& text, const std::string& font, double width,
                      bool centred) {
    cairo_matrix_t m;
    cairo_get_matrix(cr, &m);
    const std::string transform = fmt::format("{} {} {} {}", m.xx, m.yx, m.xy, m.yy);
    std::string key = fmt::format("{}|{}|{}|{}|{}", transform, font, width, centred, text);
    if (auto it = layouts_.find(key); it != layouts_.end()) return it->second;
    PangoLayout* layout = pango_layout_new(context(cr, transform));
    PangoFontDescription* desc = pango_font_description_from_string(font.c_str());
    pango_layout_set_font_description(layout, desc);
    pango_font_description_free(desc);
    if (width > 0.0) {
      pango_layout_set_width(layout, static_cast<int>(width * PANGO_SCALE));
      pango_layout_set_wrap(layout, PANGO_WRAP_WORD_CHAR);
    }
    if (centred) pango_layout_set_alignment(layout, PANGO_ALIGN_CENTER);
    pango_layout_set_text(layout, text.c_str(), -1);
    layouts_.emplace(std::move(key), layout);
    return layout;
  }

 private:
  PangoContext* context(cairo_t* cr, const std::string& transform) {
    if (auto it = contexts_.find(transform); it != contexts_.end()) return it->second;
    PangoContext* ctx = pango_cairo_create_context(cr);
    pango_cairo_context_set_resolution(ctx, 72.0);
    contexts_.emplace(transform, ctx);
    return ctx;
  }

  std::unordered_map<std::string, PangoContext*> contexts_;
  std::unordered_map<std::string, PangoLayout*> layouts_;
};

PangoLayout* make_layout(cairo_t* cr, const std::string& text, const std::string& font,
                         double width = 0.0, bool centred = false) {
  return LayoutCache::of(cr).layout(cr, text, font, width, centred);
}

std::pair<double, double> size_of(PangoLayout* layout) {
  int w = 0, h = 0;
  pango_layout_get_size(layout, &w, &h);
  return {static_cast<double>(w) / PANGO_SCALE, static_cast<double>(h) / PANGO_SCALE};
}

void set_colour(cairo_t* cr, const Colour& c, double alpha = 1.0) {
  cairo_set_source_rgba(cr, c[0], c[1], c[2], alpha);
}

// Text with its anchor at (x, y): ax, ay in {0, 0.5, 1} pick left/centre/right and
// top/middle/bottom.
void label(cairo_t* cr, const std::string& text, const char* font, double x, double y, double ax,
           double ay, const Colour& colour = {0, 0, 0}) {
  PangoLayout* layout = make_layout(cr, text, font);
  const auto [w, h] = size_of(layout);
  set_colour(cr, colour);
  cairo_move_to(cr, x - ax * w, y - ay * h);
  pango_cairo_show_layout(cr, layout);
  cairo_new_path(cr);  // the move leaves a current point an arc would join with a line
}

struct Range {
  double lo = std::numeric_limits<double>::infinity();
  double hi = -std::numeric_limits<double>::infinity();
  void add(double v) {
    if (!std::isfinite(v)) return;
    lo = std::min(lo, v);
    hi = std::max(hi, v);
  }
  bool empty() const { return !(lo <= hi); }
};

double tick_step(const std::vector<double>& ticks) {
  return ticks.size() > 1 ? ticks[1] - ticks[0] : 1.0;
}

cairo_status_t append_to_string(void* closure, const unsigned char* data, unsigned int length) {
  static_cast<std::string*>(closure)->append(reinterpret_cast<const char*>(data), length);
  return CAIRO_STATUS_SUCCESS;
}

}  // namespace

std::vector<double> nice_ticks(double lo, double hi, int target, bool integer) {
  if (!(lo <= hi)) return {};
  if (hi - lo < 1e-12 * std::max(1.0, std::fabs(hi))) {
    lo -= 1.0;
    hi += 1.0;
  }
  const double raw = (hi - lo) / std::max(1, target);
  const double magnitude = std::pow(10.0, std::floor(std::log10(raw)));
  const double residual = raw / magnitude;
  double step = (residual < 1.5   ? 1.0
                 : residual < 3.0 ? 2.0
                 : residual < 7.0 ? 5.0
                                  : 10.0) *
                magnitude;
  if (integer) step = std::max(1.0, std::round(step));
  // Whole multiples of the step, each computed from its index: no error piles up along the axis.
  std::vector<double> ticks;
  const auto first = static_cast<long long>(std::ceil(lo / step - 1e-9));
  const auto last = static_cast<long long>(std::floor(hi / step + 1e-9));
  for (long long n = first; n <= last; ++n) ticks.push_back(static_cast<double>(n) * step);
  return ticks;
}

std::string tick_label(double value, double step) {
  const int decimals = step >= 1.0 ? 0 : static_cast<int>(std::ceil(-std::log10(step) - 1e-9));
  return fmt::format("{:.{}f}", value, std::clamp(decimals, 0, 8));
}

double text_height(cairo_t* cr, const std::string& text, const std::string& font, double width) {
  return size_of(make_layout(cr, text, font, width)).second;
}

double draw_text(cairo_t* cr, const std::string& text, const std::string& font, double x, double y,
                 double width, const Colour& colour, bool centred) {
  PangoLayout* layout = make_layout(cr, text, font, width, centred);
  set_colour(cr, colour);
  cairo_move_to(cr, x, y);
  pango_cairo_show_layout(cr, layout);
  cairo_new_path(cr);
  return size_of(layout).second;
}

void draw(cairo_t* cr, const Plot& plot, double x, double y, double w, double h) {
  cairo_save(cr);
  // The data's extent, error bars, bands and reference lines included.
  Range xr, yr;
  for (const auto& s : plot.series)
    for (std::size_t k = 0; k < s.x.size(); ++k) {
      xr.add(s.x[k]);
      const double e = k < s.err.size() ? std::fabs(s.err[k]) : 0.0;
      yr.add(s.y[k] - e);
      yr.add(s.y[k] + e);
    }
  for (const auto& l : plot.lines) yr.add(l.y);
  if (xr.empty()) xr = {0.0, 1.0};
  if (yr.empty()) yr = {0.0, 1.0};
  // Room around the data, so no point sits on the frame.
  if (plot.x.integer) {
    xr = {xr.lo - 0.5, xr.hi + 0.5};
  } else {
    const double pad_x = std::max((xr.hi - xr.lo) * 0.04, 1e-9);
    xr = {xr.lo - pad_x, xr.hi + pad_x};
  }
  // A flat series (one session, equal means) still gets an axis of a sensible height.
  const double mid = (yr.lo + yr.hi) / 2;
  if (yr.hi - yr.lo <= 1e-12 * std::max(1.0, std::fabs(mid))) {
    const double half = std::fabs(mid) > 0.0 ? 1e-3 * std::fabs(mid) : 1.0;
    yr = {mid - half, mid + half};
  }
  const double pad_y = (yr.hi - yr.lo) * 0.06;
  // As many x ticks as their labels leave room for, with a gap between labels.
  auto xticks = nice_ticks(xr.lo, xr.hi, 6, plot.x.integer);
  for (int target = 5; target >= 2; --target) {
    double widest = 0.0;
    for (double t : xticks)
      widest = std::max(
          widest, size_of(make_layout(cr, tick_label(t, tick_step(xticks)), kTickFont)).first);
    const double room = (w - 40.0) / static_cast<double>(std::max<std::size_t>(1, xticks.size()));
    if (widest + 6.0 <= room) break;
    xticks = nice_ticks(xr.lo, xr.hi, target, plot.x.integer);
  }
  const auto yticks = nice_ticks(yr.lo - pad_y, yr.hi + pad_y, 5);
  // Axes end on ticks (or just beyond the data for counts), so every label is a round number.
  const double xs = tick_step(xticks), ys = tick_step(yticks);
  const double x0 = plot.x.integer ? xr.lo : std::min(xr.lo, std::floor(xr.lo / xs) * xs);
  const double x1 = plot.x.integer ? xr.hi : std::max(xr.hi, std::ceil(xr.hi / xs) * xs);
  const double y0 = std::min(yr.lo - pad_y, std::floor((yr.lo - pad_y) / ys) * ys);
  const double y1 = std::max(yr.hi + pad_y, std::ceil((yr.hi + pad_y) / ys) * ys);

  // Frame: title and legend above, y label and ticks left, x ticks and label below.
  double width_of_y_ticks = 0.0;
  for (double t : yticks)
    width_of_y_ticks =
        std::max(width_of_y_ticks, size_of(make_layout(cr, tick_label(t, ys), kTickFont)).first);
  const double title_h = plot.title.empty() ? 0.0 : 13.0;
  // The legend: items of one row each, wrapped to the plot's width.
  struct Item {
    std::string text;
    Colour colour;
    bool line, dashed;
    double width;
  };
  std::vector<Item> items;
  for (const auto& s : plot.series)
    if (!s.label.empty())
      items.push_back({s.label, s.colour, s.style != Series::Style::points, false, 0.0});
  for (const auto& l : plot.lines)
    if (!l.label.empty()) items.push_back({l.label, l.colour, true, l.dashed, 0.0});
  for (auto& it : items)
    it.width = 15.0 + size_of(make_layout(cr, it.text, kTickFont)).first + 10.0;
  const double left = x + 14.0 + width_of_y_ticks + 4.0, right = x + w - 12.0;
  std::vector<std::vector<const Item*>> rows;
  double used = 0.0;
  for (const auto& it : items) {
    if (rows.empty() || used + it.width > right - left) {
      rows.emplace_back();
      used = 0.0;
    }
    rows.back().push_back(&it);
    used += it.width;
  }
  const double legend_h = 10.0 * static_cast<double>(rows.size()) + (rows.empty() ? 0.0 : 1.0);
  const double top = y + title_h + legend_h + 4.0, bottom = y + h - 24.0;
  auto sx = [&](double v) { return left + (v - x0) / (x1 - x0) * (right - left); };
  auto sy = [&](double v) { return bottom - (v - y0) / (y1 - y0) * (bottom - top); };

  if (!plot.title.empty()) label(cr, plot.title, kTitleFont, x + w / 2, y + 1.0, 0.5, 0.0);
  for (std::size_t row = 0; row < rows.size(); ++row) {
    double lx = left;
    const double ly = y + title_h + 5.0 + 10.0 * static_cast<double>(row);
    for (const Item* it : rows[row]) {
      set_colour(cr, it->colour);
      cairo_set_line_width(cr, 1.0);
      if (it->dashed) {
        const double dash[] = {3.0, 2.0};
        cairo_set_dash(cr, dash, 2, 0.0);
      }
      if (it->line) {
        cairo_move_to(cr, lx, ly);
        cairo_line_to(cr, lx + 12.0, ly);
        cairo_stroke(cr);
      } else {
        cairo_new_sub_path(cr);
        cairo_arc(cr, lx + 6.0, ly, 2.2, 0, 2 * M_PI);
        cairo_fill(cr);
      }
      cairo_set_dash(cr, nullptr, 0, 0.0);
      label(cr, it->text, kTickFont, lx + 15.0, ly, 0.0, 0.5);
      lx += it->width;
    }
  }

  // Grid and ticks.
  cairo_set_line_width(cr, 0.4);
  for (double t : yticks) {
    cairo_set_source_rgb(cr, 0.88, 0.88, 0.88);
    cairo_move_to(cr, left, sy(t));
    cairo_line_to(cr, right, sy(t));
    cairo_stroke(cr);
    label(cr, tick_label(t, ys), kTickFont, left - 3.0, sy(t), 1.0, 0.5);
  }
  for (double t : xticks) {
    if (t < x0 - 1e-9 || t > x1 + 1e-9) continue;
    cairo_set_source_rgb(cr, 0.88, 0.88, 0.88);
    cairo_move_to(cr, sx(t), top);
    cairo_line_to(cr, sx(t), bottom);
    cairo_stroke(cr);
    label(cr, tick_label(t, xs), kTickFont, sx(t), bottom + 2.0, 0.5, 0.0);
  }
  cairo_set_source_rgb(cr, 0.45, 0.45, 0.45);
  cairo_set_line_width(cr, 0.7);
  cairo_rectangle(cr, left, top, right - left, bottom - top);
  cairo_stroke(cr);
  label(cr, plot.x.label, kLabelFont, (left + right) / 2, y + h - 1.0, 0.5, 1.0);
  cairo_save(cr);
  cairo_translate(cr, x + 1.0, (top + bottom) / 2);
  cairo_rotate(cr, -M_PI / 2);
  label(cr, plot.y.label, kLabelFont, 0.0, 0.0, 0.5, 0.0);
  cairo_restore(cr);

  // Data, clipped to the frame.
  cairo_save(cr);
  cairo_rectangle(cr, left, top, right - left, bottom - top);
  cairo_clip(cr);
  for (const auto& l : plot.lines) {
    set_colour(cr, l.colour);
    cairo_set_line_width(cr, 0.9);
    if (l.dashed) {
      const double dash[] = {3.0, 2.0};
      cairo_set_dash(cr, dash, 2, 0.0);
    }
    cairo_move_to(cr, left, sy(l.y));
    cairo_line_to(cr, right, sy(l.y));
    cairo_stroke(cr);
    cairo_set_dash(cr, nullptr, 0, 0.0);
  }
  for (const auto& s : plot.series) {
    const std::size_t n = std::min(s.x.size(), s.y.size());
    if (n == 0) continue;
    switch (s.style) {
      case Series::Style::band:
        if (s.err.size() >= n) {
          set_colour(cr, s.colour, 0.18);
          cairo_move_to(cr, sx(s.x[0]), sy(s.y[0] + s.err[0]));
          for (std::size_t k = 1; k < n; ++k) cairo_line_to(cr, sx(s.x[k]), sy(s.y[k] + s.err[k]));
          for (std::size_t k = n; k-- > 0;) cairo_line_to(cr, sx(s.x[k]), sy(s.y[k] - s.err[k]));
          cairo_close_path(cr);
          cairo_fill(cr);
        }
        [[fallthrough]];
      case Series::Style::line:
        set_colour(cr, s.colour);
        cairo_set_line_width(cr, 1.0);
        cairo_move_to(cr, sx(s.x[0]), sy(s.y[0]));
        for (std::size_t k = 1; k < n; ++k) cairo_line_to(cr, sx(s.x[k]), sy(s.y[k]));
        cairo_stroke(cr);
        if (s.style == Series::Style::band)
          for (std::size_t k = 0; k < n; ++k) {
            cairo_new_sub_path(cr);
            cairo_arc(cr, sx(s.x[k]), sy(s.y[k]), 1.8, 0, 2 * M_PI);
            cairo_fill(cr);
          }
        break;
      case Series::Style::points:
        set_colour(cr, s.colour);
        cairo_set_line_width(cr, 0.7);
        for (std::size_t k = 0; k < n; ++k) {
          if (k < s.err.size() && s.err[k] > 0.0) {
            const double px = sx(s.x[k]);
            cairo_move_to(cr, px, sy(s.y[k] - s.err[k]));
            cairo_line_to(cr, px, sy(s.y[k] + s.err[k]));
            cairo_move_to(cr, px - 2.0, sy(s.y[k] - s.err[k]));
            cairo_line_to(cr, px + 2.0, sy(s.y[k] - s.err[k]));
            cairo_move_to(cr, px - 2.0, sy(s.y[k] + s.err[k]));
            cairo_line_to(cr, px + 2.0, sy(s.y[k] + s.err[k]));
            cairo_stroke(cr);
          }
          cairo_new_sub_path(cr);
          cairo_arc(cr, sx(s.x[k]), sy(s.y[k]), 2.2, 0, 2 * M_PI);
          cairo_fill(cr);
        }
        break;
    }
  }
  cairo_restore(cr);
  cairo_restore(cr);
}

std::string to_svg(const Plot& plot, double w, double h) {
  std::string out;
  out.reserve(std::size_t{64} << 10);  // a report's figure: tens of kB, written in small pieces
  cairo_surface_t* surface = cairo_svg_surface_create_for_stream(append_to_string, &out, w, h);
  cairo_svg_surface_restrict_to_version(surface, CAIRO_SVG_VERSION_1_1);
  cairo_t* cr = cairo_create(surface);
  cairo_set_source_rgb(cr, 1, 1, 1);
  cairo_paint(cr);
  draw(cr, plot, 0, 0, w, h);
  cairo_destroy(cr);
  cairo_surface_finish(surface);
  const cairo_status_t status = cairo_surface_status(surface);
  cairo_surface_destroy(surface);
  if (status != CAIRO_STATUS_SUCCESS)
    throw std::runtime_error(std::string("figure: ") + cairo_status_to_string(status));
  // Cairo names the drawing's group after a count of every surface the process has made, so
  // the same figure came out with another id after other drawings, or beside a PDF laid out
  // on another thread. Nothing refers to the id: one name makes a figure's bytes its own.
  constexpr std::string_view kGroup = "<g id=\"surface";
  if (const auto at = out.find(kGroup); at != std::string::npos) {
    const auto digits = at + kGroup.size();
    const auto end = out.find('"', digits);
    if (end != std::string::npos) out.replace(digits, end - digits, "1");
  }
  return out;
}

std::string to_png(const Plot& plot, double w, double h, double scale) {
  cairo_surface_t* surface = cairo_image_surface_create(
      CAIRO_FORMAT_ARGB32, static_cast<int>(w * scale), static_cast<int>(h * scale));
  cairo_t* cr = cairo_create(surface);
  cairo_scale(cr, scale, scale);
  cairo_set_source_rgb(cr, 1, 1, 1);
  cairo_paint(cr);
  draw(cr, plot, 0, 0, w, h);
  cairo_destroy(cr);
  std::string out;
  const cairo_status_t status = cairo_surface_write_to_png_stream(surface, append_to_string, &out);
  cairo_surface_destroy(surface);
  if (status != CAIRO_STATUS_SUCCESS)
    throw std::runtime_error(std::string("figure: ") + cairo_status_to_string(status));
  return out;
}

}  // namespace hb::report::figures
