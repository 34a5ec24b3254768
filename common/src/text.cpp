#include "hb/common/text.hpp"

#include <algorithm>
#include <cmath>
#include <cstdint>

#include <fmt/format.h>

namespace hb::common {

namespace {

bool continuation_byte(char c) { return (static_cast<unsigned char>(c) & 0xC0) == 0x80; }

// Edits between two words, an adjacent swap ("rnu" for "run") counting as one.
std::size_t edit_distance(const std::string& a, const std::string& b) {
  std::vector<std::vector<std::size_t>> d(a.size() + 1, std::vector<std::size_t>(b.size() + 1));
  for (std::size_t i = 0; i <= a.size(); ++i) d[i][0] = i;
  for (std::size_t j = 0; j <= b.size(); ++j) d[0][j] = j;
  for (std::size_t i = 1; i <= a.size(); ++i)
    for (std::size_t j = 1; j <= b.size(); ++j) {
      d[i][j] = std::min(
          {d[i - 1][j] + 1, d[i][j - 1] + 1, d[i - 1][j - 1] + (a[i - 1] == b[j - 1] ? 0 : 1)});
      if (i > 1 && j > 1 && a[i - 1] == b[j - 2] && a[i - 2] == b[j - 1])
        d[i][j] = std::min(d[i][j], d[i - 2][j - 2] + 1);
    }
  return d[a.size()][b.size()];
}

std::string pad(const std::string& cell, std::size_t width, bool right) {
  const std::size_t w = display_width(cell);
  const std::string fill(width > w ? width - w : 0, ' ');
  return right ? fill + cell : cell + fill;
}

std::string without_trailing_spaces(std::string line) {
  line.erase(line.find_last_not_of(' ') + 1);
  return line;
}

}  // namespace

std::string format_duration(double seconds) {
  const auto total = static_cast<long>(std::lround(std::max(0.0, seconds)));
  if (total >= 3600)
    return fmt::format("{}h{:02}m{:02}s", total / 3600, total / 60 % 60, total % 60);
  if (total >= 60) return fmt::format("{}m{:02}s", total / 60, total % 60);
  return fmt::format("{}s", total);
}

std::size_t display_width(std::string_view text) {
  std::size_t w = 0;
  for (std::size_t i = 0; i < text.size(); ++i) {
    if (text[i] == '\033' && i + 1 < text.size() && text[i + 1] == '[') {
      i += 2;
      while (i < text.size() && !(text[i] >= '@' && text[i] <= '~')) ++i;
      continue;
    }
    if (text[i] == '\r' || continuation_byte(text[i])) continue;
    ++w;
  }
  return w;
}

std::string truncate_to_width(std::string_view text, std::size_t width) {
  if (display_width(text) <= width) return std::string(text);
  if (width == 0) return "";
  std::string out;
  std::size_t w = 0;
  for (std::size_t i = 0; i < text.size(); ++i) {
    if (!continuation_byte(text[i]) && ++w > width - 1) break;
    out += text[i];
  }
  return out + "…";
}

std::string wrap_text(std::string_view text, std::size_t width, std::string_view first_indent,
                      std::string_view indent) {
  // A line that fits keeps its spacing (aligned columns, "[  0%]").
  if (display_width(first_indent) + display_width(text) <= width)
    return std::string(first_indent) + std::string(text) + "\n";
  std::string out;
  std::string line(first_indent);
  bool line_has_word = false;
  auto end_line = [&] {
    out += without_trailing_spaces(line) + "\n";
    line = std::string(indent);
    line_has_word = false;
  };
  std::size_t pos = 0;
  while (pos < text.size()) {
    // A word and the spaces before it, which it keeps unless it starts a line.
    const std::size_t start = std::min(text.find_first_not_of(' ', pos), text.size());
    const std::string spaces(start - pos, ' ');
    const std::size_t next = std::min(text.find(' ', start), text.size());
    std::string word(text.substr(start, next - start));
    pos = next;
    if (word.empty()) continue;
    const std::string sep = line_has_word ? spaces : "";
    if (line_has_word && display_width(line) + sep.size() + display_width(word) > width) end_line();
    // A word no line can hold (a long path) is cut at the line's end, never left to overflow.
    while (display_width(line) + display_width(word) > width) {
      const std::size_t used = display_width(line);
      const std::size_t fits = width > used ? width - used : 1;
      std::size_t w = 0, i = 0;
      for (; i < word.size(); ++i)
        if (!continuation_byte(word[i]) && ++w > fits) break;
      line += word.substr(0, i);
      word.erase(0, i);
      line_has_word = true;
      end_line();
    }
    if (word.empty()) continue;
    line += (line_has_word ? spaces : "") + word;
    line_has_word = true;
  }
  if (line_has_word || out.empty()) end_line();
  return out;
}

std::string format_table(const std::vector<TextColumn>& columns,
                         const std::vector<std::vector<std::string>>& rows, std::size_t width,
                         std::string_view indent, std::size_t gap) {
  const std::size_t n = columns.size();
  if (n == 0) return "";
  std::vector<std::size_t> w(n);
  for (std::size_t c = 0; c < n; ++c) {
    w[c] = std::max(columns[c].min_width, display_width(columns[c].header));
    for (const auto& row : rows)
      if (c < row.size()) w[c] = std::max(w[c], display_width(row[c]));
  }
  const std::size_t margin = display_width(indent);
  auto total = [&](const std::vector<std::size_t>& cols) {
    std::size_t t = margin + gap * (cols.size() - 1);
    for (std::size_t c : cols) t += w[c];
    return t;
  };
  std::vector<std::size_t> all(n);
  for (std::size_t c = 0; c < n; ++c) all[c] = c;
  // Free text gives way first, the widest cut first, never below its header; but only when
  // that is enough to keep the rows on one line each: a table going on in blocks anyway
  // keeps its text whole.
  const std::vector<std::size_t> natural = w;
  while (total(all) > width) {
    std::size_t widest = n;
    for (std::size_t c = 0; c < n; ++c)
      if (columns[c].may_shorten &&
          w[c] > std::max<std::size_t>(display_width(columns[c].header), 4) &&
          (widest == n || w[c] > w[widest]))
        widest = c;
    if (widest == n) break;
    --w[widest];
  }
  if (total(all) > width) w = natural;
  // Then the columns go on in blocks below, each after the first column again.
  std::vector<std::vector<std::size_t>> blocks;
  std::vector<std::size_t> block = {0};
  for (std::size_t c = 1; c < n; ++c) {
    block.push_back(c);
    if (block.size() > 2 && total(block) > width) {
      block.pop_back();
      blocks.push_back(block);
      block = {0, c};
    }
  }
  blocks.push_back(block);
  // A column too wide for a block of its own is cut to fit.
  for (const auto& b : blocks)
    if (total(b) > width) {
      const std::size_t others = total(b) - w[b.back()];
      w[b.back()] = width > others ? std::max<std::size_t>(1, width - others) : 1;
    }

  std::string out;
  for (std::size_t k = 0; k < blocks.size(); ++k) {
    if (k > 0) out += "\n";
    auto line = [&](auto cell_of) {
      std::string s(indent);
      for (std::size_t i = 0; i < blocks[k].size(); ++i) {
        const std::size_t c = blocks[k][i];
        if (i > 0) s += std::string(gap, ' ');
        s += pad(truncate_to_width(cell_of(c), w[c]), w[c], columns[c].right_aligned);
      }
      out += without_trailing_spaces(s) + "\n";
    };
    line([&](std::size_t c) { return columns[c].header; });
    for (const auto& row : rows)
      line([&](std::size_t c) { return c < row.size() ? row[c] : std::string(); });
  }
  return out;
}

std::string printable(std::string_view text, std::size_t max_bytes) {
  std::string out;
  const std::size_t n = std::min(text.size(), max_bytes);
  std::size_t i = 0;
  while (i < n) {
    const auto b = static_cast<unsigned char>(text[i]);
    // The length of a well-formed UTF-8 sequence starting here (RFC 3629 §4), 0 if none.
    std::size_t len = 0;
    if (b >= 0x20 && b < 0x7F)
      len = 1;
    else if (b >= 0xC2 && b <= 0xDF)
      len = 2;
    else if (b >= 0xE0 && b <= 0xEF)
      len = 3;
    else if (b >= 0xF0 && b <= 0xF4)
      len = 4;
    bool ok = len > 0 && i + len <= n;
    for (std::size_t k = 1; ok && k < len; ++k) ok = continuation_byte(text[i + k]);
    if (ok && len >= 3) {
      // No overlong forms, UTF-16 surrogates or code points beyond U+10FFFF.
      const auto b1 = static_cast<unsigned char>(text[i + 1]);
      ok = !(b == 0xE0 && b1 < 0xA0) && !(b == 0xED && b1 >= 0xA0) && !(b == 0xF0 && b1 < 0x90) &&
           !(b == 0xF4 && b1 >= 0x90);
    }
    if (ok) {
      out.append(text.substr(i, len));
      i += len;
    } else {
      out += fmt::format("\\x{:02X}", b);
      ++i;
    }
  }
  if (n < text.size()) out += "…";
  return out;
}

std::string nearest(const std::string& word, const std::vector<std::string>& candidates) {
  std::string best;
  std::size_t best_d = std::string::npos;
  for (const auto& c : candidates) {
    // Edits are at least the difference in length: a word far longer than every candidate
    // (a hostile key of a megabyte) is no typo, and is not measured.
    const std::size_t gap =
        word.size() > c.size() ? word.size() - c.size() : c.size() - word.size();
    if (gap > 3) continue;
    const std::size_t d = edit_distance(word, c);
    if (d < best_d) best = c, best_d = d;
  }
  // A typo is a slip of a character or two, not another word.
  const std::size_t allowed = std::max<std::size_t>(1, std::min<std::size_t>(3, word.size() / 3));
  return best_d <= allowed ? best : "";
}

std::string unsafe_text(std::string_view text) {
  for (std::size_t i = 0; i < text.size();) {
    const auto b = static_cast<unsigned char>(text[i]);
    std::size_t n = b < 0x80             ? 1
                    : (b & 0xE0) == 0xC0 ? 2
                    : (b & 0xF0) == 0xE0 ? 3
                    : (b & 0xF8) == 0xF0 ? 4
                                         : 0;
    if (n == 0 || i + n > text.size()) return "it is not UTF-8 text";
    char32_t c = n == 1 ? b : n == 2 ? b & 0x1F : n == 3 ? b & 0x0F : b & 0x07;
    for (std::size_t k = 1; k < n; ++k) {
      if (!continuation_byte(text[i + k])) return "it is not UTF-8 text";
      c = (c << 6) | (static_cast<unsigned char>(text[i + k]) & 0x3F);
    }
    // Overlong forms and surrogates would let a refused character through in disguise.
    constexpr char32_t kShortest[] = {0, 0, 0x80, 0x800, 0x10000};
    if (c < kShortest[n] || c > 0x10FFFF || (c >= 0xD800 && c <= 0xDFFF))
      return "it is not UTF-8 text";
    const bool control = c < 0x20 || (c >= 0x7F && c <= 0x9F);
    const bool separator = c == 0x2028 || c == 0x2029;
    const bool bidi = c == 0x061C || c == 0x200E || c == 0x200F || (c >= 0x202A && c <= 0x202E) ||
                      (c >= 0x2066 && c <= 0x2069);
    if (control || separator || bidi)
      return fmt::format("it contains U+{:04X}, {}", static_cast<std::uint32_t>(c),
                         control     ? "a control character"
                         : separator ? "a line or paragraph separator"
                                     : "a bidirectional control");
    i += n;
  }
  return "";
}

}  // namespace hb::common
