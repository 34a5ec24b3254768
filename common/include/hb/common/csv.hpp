#pragma once
// CSV as spreadsheets write it and RFC 4180 defines it: a UTF-8 byte-order mark, ',' ';' or
// tab between fields (Excel writes ';' where the decimal separator is a comma), quoted
// fields with doubled quotes and line breaks inside. Reading is libcsv's.
#include <cstddef>
#include <iosfwd>
#include <string>
#include <vector>

namespace hb::common {

struct CsvTable {
  std::vector<std::string> header;
  struct Row {
    std::vector<std::string> fields;
    std::size_t line = 0;  // the line the record ends on, from 1, for messages
  };
  std::vector<Row> rows;
  char delimiter = ',';
  bool byte_order_mark = false;
  std::string line_end = "\n";  // what the input used: "\r\n" or "\n"
};

// The whole text; InputError naming `name` and the line for text that is not CSV (an
// unterminated quote, a record with more fields than the header).
CsvTable read_csv(std::istream& in, const std::string& name);

// One record: fields quoted where RFC 4180 needs it, joined by `delimiter`, then `line_end`.
std::string csv_record(const std::vector<std::string>& fields, char delimiter = ',',
                       const std::string& line_end = "\r\n");

}  // namespace hb::common
