#include "hb/hmr2300/frame_parser.hpp"

#include <algorithm>
#include <cstring>
#include <iterator>

namespace hb::hmr2300 {

namespace {

// A line this long without CR cannot be a frame or a reply; keep the tail for a resync.
constexpr std::size_t kMaxLineBytes = 64;
constexpr std::size_t kAsciiLineBytes = kAsciiFrameBytes - 1;  // without the CR
constexpr std::size_t kFieldBytes = 7;                         // sign, 2 digits, comma, 3 digits
constexpr std::size_t kFieldStart[3] = {0, 9, 18};             // datasheet byte positions

bool is_digit(char c) { return c >= '0' && c <= '9'; }
bool in_range(std::int32_t v) { return v >= -kMaxCounts && v <= kMaxCounts; }

// One positional field: drop commas and spaces ([?] blanked sign and zeros), then an optional
// sign and 1-5 digits.
bool parse_field(std::string_view field, std::int32_t& value) {
  bool negative = false;
  bool sign_allowed = true;
  int digits = 0;
  std::int32_t v = 0;
  for (char c : field) {
    if (c == ' ' || c == ',') continue;
    if (sign_allowed && (c == '-' || c == '+')) {
      negative = c == '-';
      sign_allowed = false;
      continue;
    }
    if (!is_digit(c) || ++digits > 5) return false;
    sign_allowed = false;
    v = v * 10 + (c - '0');
  }
  if (digits == 0) return false;
  value = negative ? -v : v;
  return in_range(value);
}

bool parse_positional(std::string_view line, Counts& counts) {
  if (line.size() < kFieldStart[2] + kFieldBytes || line.size() > kAsciiLineBytes) return false;
  for (std::size_t i = 0; i < line.size(); ++i) {
    const bool separator = i == 7 || i == 8 || i == 16 || i == 17 || i >= 25;
    if (separator && line[i] != ' ') return false;
  }
  for (std::size_t axis = 0; axis < 3; ++axis) {
    if (!parse_field(line.substr(kFieldStart[axis], kFieldBytes), counts[axis])) return false;
  }
  return true;
}

// Fallback for lines that do not keep the datasheet columns: three signed integers separated by
// spaces, commas inside a number, a sign that may be followed by spaces.
bool parse_tokens(std::string_view line, Counts& counts) {
  std::size_t i = 0;
  std::size_t n = 0;
  const auto skip_spaces = [&] {
    while (i < line.size() && line[i] == ' ') ++i;
  };
  while (true) {
    skip_spaces();
    if (i == line.size()) break;
    if (n == 3) return false;
    bool negative = false;
    if (line[i] == '-' || line[i] == '+') {
      negative = line[i] == '-';
      ++i;
      skip_spaces();
    }
    int digits = 0;
    std::int32_t v = 0;
    while (i < line.size() && (is_digit(line[i]) || line[i] == ',')) {
      if (line[i] != ',') {
        if (++digits > 5) return false;
        v = v * 10 + (line[i] - '0');
      }
      ++i;
    }
    if (digits == 0 || (i < line.size() && line[i] != ' ')) return false;
    counts[n] = negative ? -v : v;
    if (!in_range(counts[n++])) return false;
  }
  return n == 3;
}

// Command replies (`OK`, `ASCII_ON`, `SER# …`, `Re-Enter`) are printable and hold a letter.
bool is_text(std::string_view line) {
  bool letter = false;
  for (char c : line) {
    if (c < 0x20 || c > 0x7e) return false;
    letter = letter || (c >= 'A' && c <= 'Z') || (c >= 'a' && c <= 'z');
  }
  return letter;
}

std::string_view trim(std::string_view s) {
  while (!s.empty() && (s.front() == ' ' || s.front() == '\n')) s.remove_prefix(1);
  while (!s.empty() && (s.back() == ' ' || s.back() == '\n')) s.remove_suffix(1);
  return s;
}

std::int32_t be16(const char* p) {
  const auto hi = static_cast<std::uint8_t>(p[0]);
  const auto lo = static_cast<std::uint8_t>(p[1]);
  return static_cast<std::int16_t>(static_cast<std::uint16_t>((hi << 8) | lo));
}

std::int32_t clamp_counts(std::int32_t v) { return std::clamp(v, -kMaxCounts, kMaxCounts); }

}  // namespace

void FrameParser::set_mode(Mode mode) {
  mode_ = mode;
  pending_.clear();
  binary_in_sync_ = true;
  line_overflowed_ = false;
}

void FrameParser::feed(std::string_view chunk, std::vector<ParserEvent>& out) {
  if (mode_ == Mode::ascii) {
    feed_ascii(chunk, out);
  } else {
    feed_binary(chunk, out);
  }
}

void FrameParser::feed_ascii(std::string_view chunk, std::vector<ParserEvent>& out) {
  while (!chunk.empty()) {
    const std::size_t cr = chunk.find(kCr);
    const std::string_view piece = chunk.substr(0, cr);
    if (cr != std::string_view::npos && cr <= kMaxLineBytes && pending_.empty() &&
        !line_overflowed_) {
      finish_line(piece, out);  // the common case: a whole line inside one chunk, no copy
    } else {
      // An overlong line is bounded here whatever the read size, so a split never changes
      // the events; LFs are dropped first so they do not count towards the bound.
      std::copy_if(piece.begin(), piece.end(), std::back_inserter(pending_),
                   [](char c) { return c != '\n'; });
      if (pending_.size() > kMaxLineBytes) {
        pending_.erase(0, pending_.size() - kAsciiLineBytes);
        line_overflowed_ = true;
      }
      if (cr == std::string_view::npos) return;
      finish_line(pending_, out);
      pending_.clear();
    }
    line_overflowed_ = false;
    chunk.remove_prefix(cr + 1);
  }
}

void FrameParser::finish_line(std::string_view raw, std::vector<ParserEvent>& out) {
  // A stray LF (a host that sends CR LF, a tty not in raw mode) is not part of the line.
  std::string cleaned;
  if (raw.find('\n') != std::string_view::npos) {
    cleaned.reserve(raw.size());
    std::copy_if(raw.begin(), raw.end(), std::back_inserter(cleaned),
                 [](char c) { return c != '\n'; });
    raw = cleaned;
  }
  ParserEvent ev;
  if (!line_overflowed_ && (parse_positional(raw, ev.counts) || parse_tokens(raw, ev.counts))) {
    ++stats_.frames;
    out.push_back(std::move(ev));
    return;
  }
  // A frame whose start was lost (truncated, or garbage before it) still ends in a whole
  // frame: keep it and count the discarded prefix.
  const bool longer =
      raw.size() > kAsciiLineBytes || (line_overflowed_ && raw.size() == kAsciiLineBytes);
  if (longer && parse_positional(raw.substr(raw.size() - kAsciiLineBytes), ev.counts)) {
    ++stats_.bad_frames;
    ++stats_.resyncs;
    ++stats_.frames;
    out.push_back(std::move(ev));
    return;
  }
  const std::string_view text = trim(raw);
  if (text.empty() && !line_overflowed_) return;
  if (!line_overflowed_ && is_text(text)) {
    ++stats_.texts;
    ev.kind = ParserEvent::Kind::text;
    ev.text = std::string(text);
    out.push_back(std::move(ev));
    return;
  }
  ++stats_.bad_frames;
  if (line_overflowed_) ++stats_.resyncs;
}

void FrameParser::feed_binary(std::string_view chunk, std::vector<ParserEvent>& out) {
  std::string_view buf = chunk;
  const bool use_pending = !pending_.empty();
  if (use_pending) {
    pending_.append(chunk);
    buf = pending_;
  }
  std::size_t i = 0;
  while (buf.size() - i >= kBinaryFrameBytes) {
    const char* p = buf.data() + i;
    ParserEvent ev;
    ev.counts = {be16(p), be16(p + 2), be16(p + 4)};
    // Data bytes may equal CR, so a frame is 7 bytes ending in CR with every axis in range.
    if (p[6] == kCr && in_range(ev.counts[0]) && in_range(ev.counts[1]) && in_range(ev.counts[2])) {
      ++stats_.frames;
      out.push_back(std::move(ev));
      i += kBinaryFrameBytes;
      binary_in_sync_ = true;
      continue;
    }
    if (binary_in_sync_) ++stats_.bad_frames;
    binary_in_sync_ = false;
    ++stats_.resyncs;
    ++i;
  }
  if (use_pending) {
    pending_.erase(0, i);
  } else {
    pending_.assign(buf.substr(i));
  }
}

std::string encode_ascii_frame(const Counts& counts) {
  std::string out(kAsciiFrameBytes, ' ');
  for (std::size_t axis = 0; axis < 3; ++axis) {
    const std::int32_t v = clamp_counts(counts[axis]);
    const std::int32_t a = v < 0 ? -v : v;
    char* f = out.data() + kFieldStart[axis];
    f[0] = v < 0 ? '-' : ' ';
    f[1] = static_cast<char>('0' + a / 10000);
    f[2] = static_cast<char>('0' + a / 1000 % 10);
    f[3] = ',';
    f[4] = static_cast<char>('0' + a / 100 % 10);
    f[5] = static_cast<char>('0' + a / 10 % 10);
    f[6] = static_cast<char>('0' + a % 10);
  }
  out.back() = kCr;
  return out;
}

std::string encode_binary_frame(const Counts& counts) {
  std::string out(kBinaryFrameBytes, kCr);
  for (std::size_t axis = 0; axis < 3; ++axis) {
    const auto u =
        static_cast<std::uint16_t>(static_cast<std::int16_t>(clamp_counts(counts[axis])));
    out[2 * axis] = static_cast<char>(u >> 8);
    out[2 * axis + 1] = static_cast<char>(u & 0xff);
  }
  return out;
}

}  // namespace hb::hmr2300
