// Correcting a CSV of any length in the memory of one row: the readings are made as they are
// read and the output is counted as it is written, so neither is ever held whole.
#include <gtest/gtest.h>
#include <sys/resource.h>

#include <istream>
#include <ostream>
#include <sstream>
#include <streambuf>
#include <string>

#include "hb/analysis/correct.hpp"
#include "hb/common/errors.hpp"

namespace hb::analysis {
namespace {

// A header, then `rows` readings, made a row at a time.
class ReadingsSource : public std::streambuf {
 public:
  explicit ReadingsSource(std::size_t rows) : rows_(rows) { set("row,x_nT,y_nT,z_nT\n"); }

 protected:
  int_type underflow() override {
    if (made_ == rows_) return traits_type::eof();
    ++made_;
    set(std::to_string(made_) + ",1234.5,-2345.25,30000\n");
    return traits_type::to_int_type(line_[0]);
  }

 private:
  void set(std::string line) {
    line_ = std::move(line);
    setg(line_.data(), line_.data(), line_.data() + line_.size());
  }
  std::size_t rows_, made_ = 0;
  std::string line_;
};

// Counts what is written and keeps the last line.
class CountingSink : public std::streambuf {
 public:
  std::size_t bytes = 0, lines = 0;
  std::string line, last;

 protected:
  int_type overflow(int_type c) override {
    if (c == traits_type::eof()) return traits_type::not_eof(c);
    ++bytes;
    if (c == '\n') {
      ++lines;
      last = std::move(line);
      line.clear();
    } else {
      line += static_cast<char>(c);
    }
    return c;
  }
};

long peak_rss_kB() {
  rusage u{};
  getrusage(RUSAGE_SELF, &u);
  return u.ru_maxrss;
}

TEST(CorrectStream, HalfAMillionRowsTakeTheMemoryOfOne) {
#if defined(__SANITIZE_ADDRESS__)
  // AddressSanitizer keeps freed memory in quarantine (256 MB by default) so a use after free
  // is caught: the peak then says nothing of what the correction holds.
  GTEST_SKIP() << "peak memory is not the program's own under AddressSanitizer";
#endif
  // B = A^-1 (W - B0) with A = 2 I and B0 = (10, 20, 30) nT.
  const calib::Mat3 A = 2.0 * calib::Mat3::Identity();
  const auto cal = calib::Calibration::affine(calib::Vec3(10, 20, 30), A);
  constexpr std::size_t kRows = 500'000;  // 15 MB in, 25 MB out: held whole, well over 50 MB
  ReadingsSource source(kRows);
  std::istream in(&source);
  CountingSink sink;
  std::ostream out(&sink);
  const long before_kB = peak_rss_kB();
  correct_csv(in, "readings.csv", out, cal, nullptr, 200000.0);
  const long grown_kB = peak_rss_kB() - before_kB;
  EXPECT_EQ(sink.lines, kRows + 1);
  EXPECT_EQ(sink.last, "500000,1234.5,-2345.25,30000,612.250,-1182.625,14985.000");
  EXPECT_LT(grown_kB, 8 * 1024) << "peak memory grew by " << grown_kB << " kB";
}

TEST(CorrectStream, ReadingRangeIsTheFullScaleOfTheDocumentsSensor) {
  const nlohmann::json by_hand = {{"model", "paper"}};
  EXPECT_DOUBLE_EQ(reading_range_nT(by_hand), 200000.0);  // ±2 G, the HMR2300's
  const nlohmann::json report = {
      {"run", {{"instruments", {{"magnetometer", {{"model", "HMR2300R"}}}}}}}};
  EXPECT_DOUBLE_EQ(reading_range_nT(report), 200000.0);
  const nlohmann::json odd = {{"run", {{"instruments", {{"magnetometer", {{"model", 7}}}}}}}};
  EXPECT_DOUBLE_EQ(reading_range_nT(odd), 200000.0);
}

TEST(CorrectStream, ARowsOwnFieldsGoThroughAndShortRowsAreFilled) {
  const auto cal = calib::Calibration::affine(calib::Vec3(0, 0, 0), calib::Mat3::Identity());
  std::istringstream in("x_nT;y_nT;z_nT;note\n1,5; 2 ;3\n");
  std::ostringstream out;
  correct_csv(in, "in.csv", out, cal, nullptr, 200000.0);
  // Where ';' separates fields ',' is the decimal mark, in the added fields too.
  EXPECT_EQ(out.str(),
            "x_nT;y_nT;z_nT;note;x_corr_nT;y_corr_nT;z_corr_nT\n1,5; 2 ;3;;1,500;2,000;3,000\n");
}

}  // namespace
}  // namespace hb::analysis
