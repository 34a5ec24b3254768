#include "hb/report/fonts.hpp"

#include <pango/pangocairo.h>

namespace hb::report {

void start_loading_fonts() {
  // The renderers lay text out with this thread's default font map. Creating it starts
  // Pango's own loading of the fontconfig configuration and caches on a thread of Pango's,
  // so asking for it early is all it takes.
  pango_cairo_font_map_get_default();
}

}  // namespace hb::report
