#include "hb/common/csv.hpp"

#include <algorithm>
#include <istream>
#include <iterator>
#include <string_view>

#include <fmt/format.h>

#include "hb/common/errors.hpp"

namespace hb::common {

namespace {

constexpr std::size_t kChunk = 1 << 16;

// The separator of the header line: the most frequent of ',' ';' tab outside quotes.
char detect_delimiter(std::string_view first_line) {
  std::size_t counts[3] = {0, 0, 0};
  const char candidates[3] = {',', ';', '\t'};
  bool quoted = false;
  for (char ch : first_line) {
    if (ch == '"') quoted = !quoted;
    if (quoted) continue;
    for (int k = 0; k < 3; ++k) counts[k] += ch == candidates[k];
  }
  const auto best = std::max_element(std::begin(counts), std::end(counts));
  return *best == 0 ? ',' : candidates[best - std::begin(counts)];
}

bool starts_with(const std::string& s, std::string_view prefix) {
  return s.compare(0, prefix.size(), prefix) == 0;
}

std::string trimmed(std::string s) {
  s.erase(s.find_last_not_of(' ') + 1);
  s.erase(0, std::min(s.find_first_not_of(' '), s.size()));
  return s;
}

}  // namespace

CsvReader::CsvReader(std::istream& in, std::string name, std::size_t max_record_bytes)
    : in_(in), name_(std::move(name)), max_record_bytes_(max_record_bytes) {
  // Enough of the start for a byte-order mark and the header line, so its separator is known
  // before it is read as a record.
  while (buffer_.size() < max_record_bytes_ && buffer_.find('\n') == std::string::npos && fill()) {
  }
  // The byte-order marks of Unicode's encoding forms (The Unicode Standard, §23.8); UTF-32LE's
  // begins with UTF-16LE's, so it is looked for first.
  if (starts_with(buffer_, std::string_view("\xFF\xFE\0\0", 4)) ||
      starts_with(buffer_, std::string_view("\0\0\xFE\xFF", 4)))
    throw InputError(name_ + ": file is UTF-32; save it as UTF-8");
  if (starts_with(buffer_, "\xFF\xFE") || starts_with(buffer_, "\xFE\xFF"))
    throw InputError(name_ + ": file is UTF-16; save it as UTF-8");
  if (starts_with(buffer_, "\xEF\xBB\xBF")) {
    byte_order_mark_ = true;
    pos_ = 3;
  }
  const std::string_view rest = std::string_view(buffer_).substr(pos_);
  const std::string_view first_line = rest.substr(0, rest.find('\n'));
  if (first_line.find('\0') != std::string_view::npos)
    throw InputError(name_ +
                     ": line 1: a NUL byte: not text (UTF-16 without a byte-order "
                     "mark?); save it as UTF-8");
  line_end_ = !first_line.empty() && first_line.back() == '\r' ? "\r\n" : "\n";
  delimiter_ = detect_delimiter(first_line);
  if (!read_record(header_)) throw InputError(name_ + ": empty input, expected a CSV header");
}

bool CsvReader::fill() {
  if (!in_) return false;
  // Consumed bytes are dropped first, so the buffer holds at most a record and a chunk.
  buffer_.erase(0, pos_);
  pos_ = 0;
  const std::size_t old = buffer_.size();
  buffer_.resize(old + kChunk);
  in_.read(buffer_.data() + old, static_cast<std::streamsize>(kChunk));
  buffer_.resize(old + static_cast<std::size_t>(in_.gcount()));
  if (in_.bad()) throw InputError(name_ + ": cannot read");
  return buffer_.size() > old;
}

int CsvReader::peek() {
  if (pos_ == buffer_.size() && !fill()) return -1;
  return static_cast<unsigned char>(buffer_[pos_]);
}

int CsvReader::take() {
  const int c = peek();
  if (c < 0) return c;
  ++pos_;
  if (c == '\n') {
    ++line_;
    column_ = 1;
  } else {
    ++column_;
  }
  return c;
}

void CsvReader::fail(const std::string& what) const {
  throw InputError(fmt::format("{}: line {}, byte {}: not CSV: {}", name_, line_, column_, what));
}

bool CsvReader::next(Record& record) {
  while (read_record(record)) {
    const bool blank = record.fields.size() == 1 && record.fields[0].empty();
    if (blank) continue;
    if (record.fields.size() > header_.fields.size())
      throw InputError(fmt::format("{}: line {}: {} fields, but the header has {}", name_,
                                   record.line, record.fields.size(), header_.fields.size()));
    return true;
  }
  return false;
}

bool CsvReader::read_record(Record& r) {
  r.fields.clear();
  r.raw.clear();
  r.line = line_;
  if (peek() < 0) return false;
  const char delimiter = delimiter_;
  auto keep = [&](int c) {
    r.raw += static_cast<char>(c);
    if (r.raw.size() > max_record_bytes_)
      throw InputError(
          fmt::format("{}: line {}: a record longer than {} bytes (a quote not closed?)", name_,
                      r.line, max_record_bytes_));
  };
  for (;;) {
    std::string field;
    int c = peek();
    while (c == ' ') {
      keep(take());
      c = peek();
    }
    if (c == '"') {
      const std::size_t quote_line = line_, quote_byte = column_;
      keep(take());
      for (;;) {
        c = take();
        if (c < 0)
          throw InputError(fmt::format("{}: line {}, byte {}: not CSV: a quote not closed", name_,
                                       quote_line, quote_byte));
        keep(c);
        if (c == '"') {
          if (peek() != '"') break;
          keep(take());
        }
        field += static_cast<char>(c);
      }
      for (c = peek(); c == ' '; c = peek()) keep(take());
      if (c >= 0 && c != delimiter && c != '\n' && c != '\r') fail("text after a closing quote");
      if (c == '\r') {
        take();
        if (peek() != '\n') fail("text after a closing quote");
        take();
        r.fields.push_back(std::move(field));
        return true;
      }
    } else {
      for (; c >= 0 && c != delimiter && c != '\n'; c = peek()) {
        if (c == '"') fail("a quote inside a field that does not start with one");
        take();
        // A record ends at "\n" or "\r\n"; a lone CR is a byte of the field.
        if (c == '\r' && peek() == '\n') {
          take();
          r.fields.push_back(trimmed(std::move(field)));
          return true;
        }
        keep(c);
        field += static_cast<char>(c);
      }
      field = trimmed(std::move(field));
    }
    r.fields.push_back(std::move(field));
    if (c < 0) return true;
    if (c == delimiter) {
      keep(take());
      continue;
    }
    take();  // '\n'
    return true;
  }
}

std::string csv_record(const std::vector<std::string>& fields, char delimiter,
                       const std::string& line_end) {
  std::string out;
  for (std::size_t k = 0; k < fields.size(); ++k) {
    if (k > 0) out += delimiter;
    const std::string& f = fields[k];
    const bool quote = f.find_first_of(std::string("\"\r\n") + delimiter) != std::string::npos ||
                       (!f.empty() && (f.front() == ' ' || f.back() == ' '));
    if (!quote) {
      out += f;
      continue;
    }
    out += '"';
    for (char ch : f) out += ch == '"' ? std::string("\"\"") : std::string(1, ch);
    out += '"';
  }
  return out + line_end;
}

}  // namespace hb::common
