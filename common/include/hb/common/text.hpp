#pragma once
// Text the program shows people, written the same wherever it is shown: the terminal's
// progress bar, the run's estimate of lab time, tables and paragraphs laid out for a width,
// and the nearest known word to a misspelt one.
#include <cstddef>
#include <string>
#include <string_view>
#include <vector>

namespace hb::common {

// A duration in whole seconds, rounded: "42s", "3m07s", "1h02m05s"; negative is "0s".
std::string format_duration(double seconds);

// The columns `text` takes on a terminal: its UTF-8 code points ("σ" and "√" take one),
// escape sequences (ESC [ ... letter) taking none.
std::size_t display_width(std::string_view text);

// The first code points of `text` that fit in `width` columns, "…" ending it when cut.
std::string truncate_to_width(std::string_view text, std::size_t width);

// `text` (one paragraph, no line breaks) broken at spaces into lines of at most `width`
// columns, the first line after `first_indent`, the others after `indent`; each line ends
// with '\n'. A word longer than a line is cut, so no line is ever wider.
std::string wrap_text(std::string_view text, std::size_t width, std::string_view first_indent,
                      std::string_view indent);

struct TextColumn {
  std::string header;
  bool right_aligned = false;  // numbers
  bool may_shorten = false;    // free text that may be cut ("…") when the table is too wide
  std::size_t min_width = 0;   // columns kept for it whatever its cells
};

// Rows under their headers, each column as wide as its widest cell, `gap` spaces apart, each
// line after `indent`. When the table is wider than `width`, the columns that may shorten are
// cut (down to their header) if that makes it fit; else the columns go on in further blocks
// below, each block repeating the first column so its rows can still be told apart.
std::string format_table(const std::vector<TextColumn>& columns,
                         const std::vector<std::vector<std::string>>& rows, std::size_t width,
                         std::string_view indent = "", std::size_t gap = 2);

// `text` safe to print inside a message, whatever its bytes: valid UTF-8 is kept; control
// characters (a NUL, ESC, a line break) and bytes that are not UTF-8 are written \xNN, so a
// hostile file can neither cut a message short nor drive the terminal. At most `max_bytes`
// of `text` are shown, "…" marking the cut.
std::string printable(std::string_view text, std::size_t max_bytes = 80);

// The candidate nearest to `word` by edit distance (an adjacent swap counting as one edit),
// or "" when none is near enough to be a likely typo.
std::string nearest(const std::string& word, const std::vector<std::string>& candidates);

// Why `text`, a name or a serial someone typed, cannot be stored and shown: "" when it can.
// Refused are what is not UTF-8, control characters (C0, DEL, C1 such as U+0085), the line
// and paragraph separators U+2028 and U+2029, and the bidirectional controls (U+202E and its
// kin), which would break a report's table or a log's lines, or show a serial reversed.
std::string unsafe_text(std::string_view text);

}  // namespace hb::common
