#pragma once
// CSV as spreadsheets write it and RFC 4180 defines it: a UTF-8 byte-order mark, ',' ';' or
// tab between fields (Excel writes ';' where the decimal separator is a comma), quoted
// fields with doubled quotes and line breaks inside.
#include <cstddef>
#include <iosfwd>
#include <string>
#include <vector>

namespace hb::common {

// Reads a CSV one record at a time, holding only that record: a file of any length takes the
// same memory. Every record also keeps its bytes as they were written, so what a program
// passes through stays byte for byte what it read. InputError naming `name`, the line and the
// byte for text that is not CSV: a quote not closed, text after a closing quote, a quote
// inside an unquoted field, a record with more fields than the header, a record longer than
// `max_record_bytes`, text in UTF-16 or UTF-32.
class CsvReader {
 public:
  struct Record {
    std::vector<std::string> fields;  // unquoted; spaces around an unquoted field dropped
    std::string raw;                  // the record's bytes, its line end left out
    std::size_t line = 0;             // the line it starts on, from 1
  };

  static constexpr std::size_t kMaxRecordBytes = 1 << 20;

  // Reads the header; InputError for an empty input.
  CsvReader(std::istream& in, std::string name, std::size_t max_record_bytes = kMaxRecordBytes);

  const Record& header() const { return header_; }
  char delimiter() const { return delimiter_; }
  bool byte_order_mark() const { return byte_order_mark_; }  // UTF-8's, kept for the output
  const std::string& line_end() const { return line_end_; }  // the header's: "\r\n" or "\n"
  const std::string& name() const { return name_; }

  // The next record that is not blank; false at the end of the input.
  bool next(Record& record);

 private:
  int peek();  // the next byte, or -1 at the end
  int take();
  bool fill();
  bool read_record(Record& record);
  [[noreturn]] void fail(const std::string& what) const;

  std::istream& in_;
  std::string name_;
  std::size_t max_record_bytes_;
  std::string buffer_;
  std::size_t pos_ = 0;
  std::size_t line_ = 1;
  std::size_t column_ = 1;  // byte on the line, from 1, for messages
  Record header_;
  char delimiter_ = ',';
  bool byte_order_mark_ = false;
  std::string line_end_ = "\n";
};

// One record: fields quoted where RFC 4180 needs it, joined by `delimiter`, then `line_end`.
std::string csv_record(const std::vector<std::string>& fields, char delimiter = ',',
                       const std::string& line_end = "\r\n");

}  // namespace hb::common
