// FrameParser and the frame encoders: datasheet check values, splits, resync.
#include <gtest/gtest.h>

#include <random>
#include <string>
#include <vector>

#include "hb/hmr2300/frame_parser.hpp"

namespace hb::hmr2300 {
namespace {

using Mode = FrameParser::Mode;

std::vector<ParserEvent> feed_all(FrameParser& p, std::string_view bytes) {
  std::vector<ParserEvent> out;
  p.feed(bytes, out);
  return out;
}

std::vector<Counts> readings_of(const std::vector<ParserEvent>& events) {
  std::vector<Counts> out;
  for (const auto& e : events) {
    if (e.kind == ParserEvent::Kind::reading) out.push_back(e.counts);
  }
  return out;
}

std::string bin(std::initializer_list<int> bytes) {
  std::string s;
  for (int b : bytes) s += static_cast<char>(b);
  return s;
}

TEST(FrameParser, BinaryDatasheetCheckValues) {
  FrameParser p(Mode::binary);
  // +0.5 G = 0x1D4C, -0.5 G = 0xE2B4, then +2 G = 0x7530 and -2 G = 0x8AD0.
  const auto ev = feed_all(p, bin({0x1D, 0x4C, 0xE2, 0xB4, 0x75, 0x30, 0x0D,  //
                                   0x8A, 0xD0, 0x00, 0x00, 0x1D, 0x4C, 0x0D}));
  const auto r = readings_of(ev);
  ASSERT_EQ(r.size(), 2u);
  EXPECT_EQ(r[0], (Counts{7500, -7500, 30000}));
  EXPECT_EQ(r[1], (Counts{-30000, 0, 7500}));
  const auto nT = counts_to_nT(r[0]);
  EXPECT_DOUBLE_EQ(nT[0], 50000.0);  // 0.5 G
  EXPECT_DOUBLE_EQ(nT[1], -50000.0);
  EXPECT_DOUBLE_EQ(nT[2], 200000.0);  // 2 G
  EXPECT_EQ(p.stats().frames, 2u);
  EXPECT_EQ(p.stats().bad_frames, 0u);
}

TEST(FrameParser, AsciiDatasheetMinusOneGauss) {
  FrameParser p(Mode::ascii);
  const auto r = readings_of(feed_all(p, "-15,000   07,500  -30,000  \r"));
  ASSERT_EQ(r.size(), 1u);
  EXPECT_EQ(r[0], (Counts{-15000, 7500, -30000}));
  EXPECT_DOUBLE_EQ(counts_to_nT(r[0])[0], -100000.0);  // -1 G
}

TEST(FrameParser, AsciiLenientSignAndBlankedZeros) {
  FrameParser p(Mode::ascii);
  const auto r = readings_of(feed_all(p,
                                      "+01,234  -    93        0  \r"  // '+', blanked zeros
                                      " 1,234  -1,234  12   \r"        // columns lost: tokens
                                      "-   5 +  6 7\r"));              // sign then spaces
  ASSERT_EQ(r.size(), 3u);
  EXPECT_EQ(r[0], (Counts{1234, -93, 0}));
  EXPECT_EQ(r[1], (Counts{1234, -1234, 12}));
  EXPECT_EQ(r[2], (Counts{-5, 6, 7}));
  EXPECT_EQ(p.stats().bad_frames, 0u);
}

TEST(FrameParser, AsciiOutOfRangeOrWrongCountIsBad) {
  FrameParser p(Mode::ascii);
  const auto ev = feed_all(p,
                           "-30,001   00,000   00,000  \r"  // beyond ±2 G
                           " 00,001   00,002  \r"           // two values
                           " 1 2 3 4\r"                     // four values
                           "\x01\x02\x03\r"                 // control bytes
                           " 00,001   00,002   00,003  \r");
  const auto r = readings_of(ev);
  ASSERT_EQ(r.size(), 1u);
  EXPECT_EQ(r[0], (Counts{1, 2, 3}));
  EXPECT_EQ(p.stats().bad_frames, 4u);
  EXPECT_EQ(p.stats().frames, 1u);
}

TEST(FrameParser, AsciiTextRepliesPassThroughInOrder) {
  FrameParser p(Mode::ascii);
  const auto ev = feed_all(p,
                           "OK\r"
                           " 00,001   00,002   00,003  \r"
                           "SER# SIM-0001\r\r"  // an empty line is nothing
                           "BAUD= 19,200\r"
                           "Re-Enter\r");
  ASSERT_EQ(ev.size(), 5u);
  EXPECT_EQ(ev[0].text, "OK");
  EXPECT_EQ(ev[1].kind, ParserEvent::Kind::reading);
  EXPECT_EQ(ev[2].text, "SER# SIM-0001");
  EXPECT_EQ(ev[3].text, "BAUD= 19,200");
  EXPECT_EQ(ev[4].text, "Re-Enter");
  EXPECT_EQ(p.stats().texts, 4u);
  EXPECT_EQ(p.stats().bad_frames, 0u);
}

// The same bytes split into two reads at every position give the same readings.
void expect_split_invariant(Mode mode, const std::string& bytes, std::size_t frames) {
  FrameParser whole(mode);
  const auto expected = readings_of(feed_all(whole, bytes));
  ASSERT_EQ(expected.size(), frames);
  for (std::size_t cut = 0; cut <= bytes.size(); ++cut) {
    FrameParser p(mode);
    std::vector<ParserEvent> ev;
    p.feed(std::string_view(bytes).substr(0, cut), ev);
    p.feed(std::string_view(bytes).substr(cut), ev);
    EXPECT_EQ(readings_of(ev), expected) << "cut at " << cut;
    EXPECT_EQ(p.stats().bad_frames, 0u) << "cut at " << cut;
  }
  FrameParser bytewise(mode);
  std::vector<ParserEvent> ev;
  for (char c : bytes) bytewise.feed(std::string_view(&c, 1), ev);
  EXPECT_EQ(readings_of(ev), expected);
}

TEST(FrameParser, AsciiSplitAtEveryBytePosition) {
  std::string bytes;
  for (const Counts& c : {Counts{-15000, 7500, 1}, Counts{0, -1, 30000}, Counts{-93, 198, -67}}) {
    bytes += encode_ascii_frame(c);
  }
  expect_split_invariant(Mode::ascii, bytes, 3);
}

TEST(FrameParser, BinarySplitAtEveryBytePosition) {
  std::string bytes;
  for (const Counts& c : {Counts{-15000, 7500, 1}, Counts{0, -1, 30000}, Counts{-93, 198, -67}}) {
    bytes += encode_binary_frame(c);
  }
  expect_split_invariant(Mode::binary, bytes, 3);
}

TEST(FrameParser, BinaryDataBytesEqualToCr) {
  FrameParser p(Mode::binary);
  // 0x0D0D = 3341, 0x000D = 13, 0xFF0D = -243: CR inside every axis.
  const Counts c{0x0D0D, 0x000D, -243};
  const std::string frame = encode_binary_frame(c);
  ASSERT_EQ(frame, bin({0x0D, 0x0D, 0x00, 0x0D, 0xFF, 0x0D, 0x0D}));
  const auto r = readings_of(feed_all(p, frame + frame + frame));
  ASSERT_EQ(r.size(), 3u);
  for (const auto& x : r) EXPECT_EQ(x, c);
  EXPECT_EQ(p.stats().bad_frames, 0u);
  EXPECT_EQ(p.stats().resyncs, 0u);
}

TEST(FrameParser, BinaryGarbageBeforeFrameResyncs) {
  FrameParser p(Mode::binary);
  const Counts c{100, -200, 300};
  const auto r = readings_of(
      feed_all(p, bin({0x80, 0x00, 0x80}) + encode_binary_frame(c) + encode_binary_frame(c)));
  ASSERT_EQ(r.size(), 2u);
  EXPECT_EQ(r[0], c);
  EXPECT_EQ(p.stats().bad_frames, 1u);  // one loss of sync
  EXPECT_EQ(p.stats().resyncs, 3u);     // three bytes dropped
}

TEST(FrameParser, BinaryTruncatedFrameThenGoodOnes) {
  FrameParser p(Mode::binary);
  const Counts good{1000, 2000, 3000};
  // The first 4 bytes of a frame whose axes are all out of range (0x8000), then good frames.
  const std::string bytes = bin({0x80, 0x00, 0x80, 0x00}) + encode_binary_frame(good) +
                            encode_binary_frame(good) + encode_binary_frame(good);
  const auto r = readings_of(feed_all(p, bytes));
  ASSERT_EQ(r.size(), 3u);
  for (const auto& x : r) EXPECT_EQ(x, good);
  EXPECT_EQ(p.stats().bad_frames, 1u);
  EXPECT_EQ(p.stats().resyncs, 4u);
}

TEST(FrameParser, AsciiGarbageOrTruncationBeforeFrameKeepsTheFrame) {
  FrameParser p(Mode::ascii);
  const Counts c{-93, 198, -67};
  // Garbage then a whole frame in one line; a truncated frame ended by CR (bad); a truncated
  // frame running into a whole one.
  const std::string bytes = std::string("\x01\xff#") + encode_ascii_frame(c) + "-01,2\r" +
                            "-01,234   00,1" + encode_ascii_frame(c);
  const auto r = readings_of(feed_all(p, bytes));
  ASSERT_EQ(r.size(), 2u);
  for (const auto& x : r) EXPECT_EQ(x, c);
  EXPECT_EQ(p.stats().bad_frames, 3u);
  EXPECT_EQ(p.stats().resyncs, 2u);
}

TEST(FrameParser, OverlongLineIsBoundedAndRecovers) {
  FrameParser p(Mode::ascii);
  std::vector<ParserEvent> ev;
  p.feed(std::string(1000, 'x'), ev);
  EXPECT_LE(p.pending_bytes(), 64u);
  const Counts c{1, 2, 3};
  p.feed(encode_ascii_frame(c), ev);
  ASSERT_EQ(readings_of(ev).size(), 1u);
  EXPECT_EQ(readings_of(ev)[0], c);
  EXPECT_TRUE(ev.size() == 1 && p.stats().bad_frames == 1);  // no text made of the garbage
}

// Found by fuzz_hmr2300_frames: a line over 64 bytes inside one read used to pass as a text
// reply or a token reading, while the same bytes split over reads were a bad frame.
TEST(FrameParser, OverlongLineGivesTheSameEventsWhateverTheReadSize) {
  const Counts c{1, 2, 3};
  const std::string bytes = std::string(70, 'A') + "\r" + "1" + std::string(70, ' ') + "2 3\r" +
                            std::string(60, '\n') + "OK\r" + encode_ascii_frame(c);
  FrameParser whole(Mode::ascii);
  const auto expected = feed_all(whole, bytes);
  ASSERT_EQ(expected.size(), 2u);
  EXPECT_EQ(expected[0].text, "OK");
  EXPECT_EQ(expected[1].counts, c);
  for (std::size_t cut = 0; cut <= bytes.size(); ++cut) {
    FrameParser p(Mode::ascii);
    std::vector<ParserEvent> ev;
    p.feed(std::string_view(bytes).substr(0, cut), ev);
    p.feed(std::string_view(bytes).substr(cut), ev);
    ASSERT_EQ(ev.size(), expected.size()) << "cut at " << cut;
    EXPECT_EQ(ev[0].text, "OK") << "cut at " << cut;
    EXPECT_EQ(ev[1].counts, c) << "cut at " << cut;
    EXPECT_EQ(p.stats().bad_frames, whole.stats().bad_frames) << "cut at " << cut;
  }
}

TEST(FrameParser, EncodersUseDatasheetLayout) {
  const std::string a = encode_ascii_frame({-93, 198, 30000});
  EXPECT_EQ(a, "-00,093   00,198   30,000  \r");
  EXPECT_EQ(a.size(), kAsciiFrameBytes);
  EXPECT_EQ(encode_binary_frame({7500, -7500, 30000}),
            bin({0x1D, 0x4C, 0xE2, 0xB4, 0x75, 0x30, 0x0D}));
  EXPECT_EQ(encode_binary_frame({40000, -40000, 0}).substr(0, 4), bin({0x75, 0x30, 0x8A, 0xD0}));
}

// Random bytes never crash the parser, its buffer stays bounded, and it re-synchronises.
TEST(FrameParser, RandomInputThenRecovery) {
  std::mt19937 rng(7);
  for (Mode mode : {Mode::ascii, Mode::binary}) {
    FrameParser p(mode);
    std::vector<ParserEvent> ev;
    std::string noise(5000, '\0');
    for (char& c : noise) c = static_cast<char>(rng() & 0xff);
    for (std::size_t i = 0; i < noise.size(); i += 37) {
      p.feed(std::string_view(noise).substr(i, 37), ev);
      ASSERT_LE(p.pending_bytes(), 64u);
    }
    ev.clear();
    const Counts c{-12345, 23456, 5};
    std::string good;
    for (int i = 0; i < 4; ++i) {
      good += mode == Mode::ascii ? encode_ascii_frame(c) : encode_binary_frame(c);
    }
    p.feed(good, ev);
    const auto r = readings_of(ev);
    ASSERT_GE(r.size(), 3u) << (mode == Mode::ascii ? "ascii" : "binary");
    EXPECT_EQ(r.back(), c);
  }
}

}  // namespace
}  // namespace hb::hmr2300
