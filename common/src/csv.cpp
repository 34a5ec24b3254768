#include "hb/common/csv.hpp"

#include <csv.h>

#include <algorithm>
#include <istream>
#include <iterator>

#include <fmt/format.h>

#include "hb/common/errors.hpp"

namespace hb::common {

namespace {

struct Collector {
  std::vector<std::vector<std::string>> records;
  std::vector<std::string> current;
  std::vector<std::size_t> record_lines;
  std::size_t line = 0;
};

void on_field(void* data, std::size_t len, void* collector) {
  auto* c = static_cast<Collector*>(collector);
  c->current.emplace_back(static_cast<const char*>(data), len);
}

void on_record(int, void* collector) {
  auto* c = static_cast<Collector*>(collector);
  c->records.push_back(std::move(c->current));
  c->record_lines.push_back(c->line);
  c->current.clear();
}

// The separator of the header line: the most frequent of ',' ';' tab outside quotes.
char detect_delimiter(const std::string& first_line) {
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

}  // namespace

CsvTable read_csv(std::istream& in, const std::string& name) {
  std::string text{std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>()};
  CsvTable table;
  if (text.rfind("\xEF\xBB\xBF", 0) == 0) {
    table.byte_order_mark = true;
    text.erase(0, 3);
  }
  const std::size_t first_end = text.find('\n');
  table.line_end = first_end != std::string::npos && first_end > 0 && text[first_end - 1] == '\r'
                       ? "\r\n"
                       : "\n";
  table.delimiter = detect_delimiter(text.substr(0, first_end));

  csv_parser parser;
  if (csv_init(&parser, CSV_STRICT | CSV_STRICT_FINI | CSV_APPEND_NULL) != 0)
    throw InputError(name + ": cannot start the CSV reader");
  csv_set_delim(&parser, static_cast<unsigned char>(table.delimiter));
  // Spaces around an unquoted field are not part of it; a tab is, when it separates fields.
  csv_set_space_func(&parser, [](unsigned char ch) { return ch == ' ' ? 1 : 0; });
  Collector collector;
  // Fed a line at a time, so each record knows the line it ends on.
  std::size_t begin = 0;
  bool failed = false;
  while (begin < text.size() && !failed) {
    const std::size_t end = std::min(text.find('\n', begin), text.size() - 1);
    ++collector.line;
    const std::size_t len = end - begin + 1;
    failed = csv_parse(&parser, text.data() + begin, len, on_field, on_record, &collector) != len;
    begin = end + 1;
  }
  if (!failed) failed = csv_fini(&parser, on_field, on_record, &collector) != 0;
  const std::string why = failed ? csv_strerror(csv_error(&parser)) : "";
  csv_free(&parser);
  if (failed)
    throw InputError(
        fmt::format("{}: line {}: not CSV ({}: a quote not closed, or text after a "
                    "closing quote)",
                    name, collector.line, why));
  if (collector.records.empty()) throw InputError(name + ": empty input, expected a CSV header");
  table.header = std::move(collector.records.front());
  for (std::size_t k = 1; k < collector.records.size(); ++k) {
    auto& fields = collector.records[k];
    if (fields.size() > table.header.size())
      throw InputError(fmt::format("{}: line {}: {} fields, but the header has {}", name,
                                   collector.record_lines[k], fields.size(), table.header.size()));
    table.rows.push_back({std::move(fields), collector.record_lines[k]});
  }
  return table;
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
