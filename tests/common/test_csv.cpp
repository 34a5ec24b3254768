// The CSV reader a record at a time: fields as RFC 4180 reads them, each record's own bytes
// kept, the line it starts on, and refusals naming line and byte.
#include <gtest/gtest.h>

#include <sstream>
#include <string>
#include <vector>

#include "hb/common/csv.hpp"
#include "hb/common/errors.hpp"

namespace hb::common {
namespace {

struct Read {
  std::vector<CsvReader::Record> records;
  char delimiter = 0;
  bool bom = false;
  std::string line_end;
};

Read read_csv_text(const std::string& text,
                   std::size_t max_record_bytes = CsvReader::kMaxRecordBytes) {
  std::istringstream in(text);
  CsvReader csv(in, "in.csv", max_record_bytes);
  Read r{{csv.header()}, csv.delimiter(), csv.byte_order_mark(), csv.line_end()};
  for (CsvReader::Record rec; csv.next(rec);) r.records.push_back(rec);
  return r;
}

std::string csv_refusal(const std::string& text, std::size_t max_record_bytes = 1 << 20) {
  try {
    (void)read_csv_text(text, max_record_bytes);
  } catch (const InputError& e) {
    return e.what();
  }
  return "";
}

TEST(CsvReader, FieldsAreUnquotedAndEachRecordKeepsItsBytesAndFirstLine) {
  const Read r =
      read_csv_text("\xEF\xBB\xBFid;note\r\n 1 ;\"a;\"\"b\"\"\r\nc\" \r\n\r\n2;\xff\rx\r\n");
  EXPECT_TRUE(r.bom);
  EXPECT_EQ(r.delimiter, ';');
  EXPECT_EQ(r.line_end, "\r\n");
  ASSERT_EQ(r.records.size(), 3u);  // the header, two rows; the blank line is skipped
  EXPECT_EQ(r.records[0].fields, (std::vector<std::string>{"id", "note"}));
  EXPECT_EQ(r.records[0].raw, "id;note");
  EXPECT_EQ(r.records[1].fields, (std::vector<std::string>{"1", "a;\"b\"\r\nc"}));
  EXPECT_EQ(r.records[1].raw, " 1 ;\"a;\"\"b\"\"\r\nc\" ");
  EXPECT_EQ(r.records[1].line, 2u);
  // A lone CR is a byte of its field; the record after a quoted line break starts on line 5.
  EXPECT_EQ(r.records[2].fields, (std::vector<std::string>{"2", "\xff\rx"}));
  EXPECT_EQ(r.records[2].line, 5u);
}

TEST(CsvReader, TheSeparatorIsTheHeadersMostFrequentOutsideQuotes) {
  EXPECT_EQ(read_csv_text("a\tb\tc\n1\t2\t3\n").delimiter, '\t');
  EXPECT_EQ(read_csv_text("\"a,b,c\";d\n").delimiter, ';');
  EXPECT_EQ(read_csv_text("single\n").delimiter, ',');
  // The last record needs no line end.
  EXPECT_EQ(read_csv_text("a,b\n1,2").records.back().raw, "1,2");
}

TEST(CsvReader, TextThatIsNotCsvIsRefusedWithLineAndByte) {
  EXPECT_EQ(csv_refusal(""), "in.csv: empty input, expected a CSV header");
  EXPECT_EQ(csv_refusal("a,b\n1,\"2\n3\n"), "in.csv: line 2, byte 3: not CSV: a quote not closed");
  EXPECT_EQ(csv_refusal("a,b\n1,\"2\"x\n"),
            "in.csv: line 2, byte 6: not CSV: text after a closing quote");
  EXPECT_EQ(csv_refusal("a,b\n1,2\"\n"),
            "in.csv: line 2, byte 4: not CSV: a quote inside a field that does not start with one");
  EXPECT_EQ(csv_refusal("a,b\n1,2,3\n"), "in.csv: line 2: 3 fields, but the header has 2");
  EXPECT_EQ(csv_refusal("a,b\n1,\"" + std::string(200, 'x') + "\"\n", 100),
            "in.csv: line 2: a record longer than 100 bytes (a quote not closed?)");
}

TEST(CsvReader, UnicodeOtherThanUtf8IsRefusedInWords) {
  EXPECT_EQ(csv_refusal("\xFF\xFE"
                        "a\0"),
            "in.csv: file is UTF-16; save it as UTF-8");
  EXPECT_EQ(csv_refusal(std::string("\0\0\xFE\xFF", 4)),
            "in.csv: file is UTF-32; save it as UTF-8");
}

}  // namespace
}  // namespace hb::common
