// The JSON reader on hostile text: nesting, size and count are bounded and refused in words
// naming the limit and where it was crossed; a duplicate key is refused; whatever bytes a key
// holds, the message stays one printable line; integers are range-checked before conversion.
#include <gtest/gtest.h>

#include <chrono>
#include <cstdint>
#include <filesystem>
#include <fstream>
#include <limits>
#include <string>

#include "hb/common/json_reader.hpp"
#include "hb/common/text.hpp"

namespace hb::common {
namespace {

std::string nested(std::size_t depth) { return std::string(depth, '[') + std::string(depth, ']'); }

// The message of the refusal of `text`, "" if it parsed.
std::string refusal(const std::string& text, const JsonLimits& limits = {}) {
  try {
    (void)parse_json(text, "deep.json", limits);
  } catch (const JsonError& e) {
    return e.what();
  }
  return "";
}

TEST(JsonLimits, NestingUpToTheLimitParsesAndOneDeeperIsRefusedWithThePath) {
  const JsonLimits limits;
  EXPECT_EQ(refusal(R"({"x":)" + nested(limits.max_depth - 1) + "}"), "");
  const std::string e = refusal(R"({"x":)" + nested(limits.max_depth) + "}");
  // The path of the container one level too deep: its start, then "…", then its end.
  EXPECT_EQ(e, "deep.json: x[0][0][0][0][0][0][0]…[0][0]: nesting deeper than 64 levels");
}

TEST(JsonLimits, VeryDeepNestingIsRefusedAtOnceWithoutGrowingWithTheDepth) {
  // 200 000 levels: quadratic path keeping took minutes and tens of GB here. The refusal
  // stops at level 65, so this is as fast as a small document.
  const auto t0 = std::chrono::steady_clock::now();
  const std::string e = refusal(R"({"x":)" + nested(200'000) + "}");
  const double s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  EXPECT_NE(e.find("nesting deeper than 64 levels"), std::string::npos) << e;
  EXPECT_LT(s, 2.0);
}

TEST(JsonLimits, SizeAndCountAreRefusedNamingTheLimit) {
  JsonLimits small;
  small.max_bytes = 100;
  small.max_values = 10;
  EXPECT_EQ(refusal("[" + std::string(200, ' ') + "]", small),
            "deep.json: (document): larger than 100 bytes (202)");
  EXPECT_EQ(refusal("[1,2,3,4,5,6,7,8,9]", small), "");  // the array and 9 numbers
  // The object, the array and 8 numbers; the 9th is one too many.
  EXPECT_EQ(refusal(R"({"a":[1,2,3,4,5,6,7,8,9,10]})", small),
            "deep.json: a[8]: more than 10 values");
}

TEST(JsonLimits, DuplicateKeysAreRefusedNamingTheKeyAndItsObject) {
  EXPECT_EQ(refusal(R"({"recipe":"nope","recipe":"quick"})"),
            "deep.json: (document): duplicate key 'recipe'");
  EXPECT_EQ(refusal(R"({"a":[{"b":1},{"b":1,"c":2,"b":3}]})"),
            "deep.json: a[1]: duplicate key 'b'");
  // The same key in two objects is no duplicate.
  EXPECT_EQ(refusal(R"({"a":{"k":1},"b":{"k":1}})"), "");
}

TEST(JsonLimits, ADocumentKeepsItsKeysInOrderAndItsNumbersExact) {
  const Json j =
      parse_json(R"({"z":1,"a":[true,null,"s",{"m":18446744073709551615}],"f":0.5})", "f.json");
  EXPECT_EQ(j.dump(), R"({"z":1,"a":[true,null,"s",{"m":18446744073709551615}],"f":0.5})");
}

TEST(JsonLimits, AKeyOfAnyBytesIsShownEscapedInOneLine) {
  const Json j = parse_json("{\"a\\u0000b\\u001b[2J\\n\": 1}", "f.json");
  try {
    JsonReader(j, "f.json").object({"recipe"});
    FAIL() << "accepted";
  } catch (const JsonError& e) {
    EXPECT_EQ(std::string(e.what()), "f.json: (document): unknown key 'a\\x00b\\x1B[2J\\x0A'");
  }
  // In a path too: the duplicate's object is named by an escaped key.
  EXPECT_EQ(refusal("{\"\\u0007\":{\"k\":1,\"k\":2}}"), "deep.json: \\x07: duplicate key 'k'");
}

TEST(JsonLimits, MalformedTextIsNamedByLineAndColumnWithItsBytesEscaped) {
  const std::string e = refusal("{\"recipe\": \"q\xff\x01");
  EXPECT_EQ(e.rfind("deep.json: (document): malformed JSON at line 1, column ", 0), 0u) << e;
  EXPECT_EQ(e.find('\x01'), std::string::npos) << e;
  EXPECT_EQ(e.find('\xff'), std::string::npos) << e;
  EXPECT_NE(refusal("[1e400]").find("malformed JSON: number overflow"), std::string::npos);
}

TEST(JsonLimits, AFileLargerThanTheLimitIsRefusedWithoutReadingItAll) {
  const auto path = std::filesystem::temp_directory_path() / "hb-test-json-limits.json";
  std::ofstream(path) << "[" << std::string(5000, ' ') << "]";
  try {
    (void)read_text_file(path.string(), 1000);
    FAIL() << "accepted";
  } catch (const JsonError& e) {
    EXPECT_EQ(e.reason(), "larger than 1000 bytes");
  }
  EXPECT_EQ(read_text_file(path.string(), 6000).size(), 5002u);
  std::filesystem::remove(path);
  // A device without end stops at the limit too.
  EXPECT_THROW((void)read_text_file("/dev/zero", 1 << 20), JsonError);
}

std::string integer_refusal(const std::string& text, std::uint64_t lo, std::uint64_t hi) {
  const Json j = parse_json(R"({"seed":)" + text + "}", "bench.json");
  try {
    (void)JsonReader(j, "bench.json").at("seed").integer(lo, hi);
  } catch (const JsonError& e) {
    return e.what();
  }
  return "";
}

TEST(JsonReaderInteger, ANumberBeyond64BitsIsRefusedNotWrapped) {
  constexpr auto kMax = std::numeric_limits<std::uint64_t>::max();
  // 2^64 is read as a double; converting it to uint64 was undefined and gave seed 0.
  EXPECT_EQ(integer_refusal("18446744073709551616", 0, kMax),
            "bench.json: seed: must be an integer 0..18446744073709551615");
  EXPECT_EQ(integer_refusal("1e300", 0, kMax),
            "bench.json: seed: must be an integer 0..18446744073709551615");
  EXPECT_EQ(integer_refusal("-1", 0, kMax), "bench.json: seed: must be an integer 0 or more");
  EXPECT_EQ(integer_refusal("18446744073709551615", 0, kMax), "");  // all 64 bits
  EXPECT_EQ(integer_refusal("1e19", 0, kMax), "");
  EXPECT_EQ(integer_refusal("70000", 1, 0xFFFF), "bench.json: seed: must be an integer 1..65535");
}

TEST(JsonReaderCount, ACountBeyond64BitsIsRefused) {
  const Json j = parse_json(R"({"n": 1e20})", "f.json");
  EXPECT_THROW((void)JsonReader(j, "f.json").at("n").count(std::numeric_limits<std::size_t>::max()),
               JsonError);
}

TEST(Printable, KeepsUtf8AndEscapesEverythingElse) {
  EXPECT_EQ(printable("B₀ σ 1 nT"), "B₀ σ 1 nT");
  EXPECT_EQ(printable(std::string("a\0b", 3)), "a\\x00b");
  EXPECT_EQ(printable("\xff\xfe"
                      "x"),
            "\\xFF\\xFEx");
  EXPECT_EQ(printable("\xed\xa0\x80"), "\\xED\\xA0\\x80");  // a UTF-16 surrogate
  EXPECT_EQ(printable("\xc0\xaf"), "\\xC0\\xAF");           // an overlong '/'
  EXPECT_EQ(printable("abcdef", 3), "abc…");
}

TEST(Nearest, AHugeWordIsNoTypoAndCostsNothing) {
  EXPECT_EQ(nearest(std::string(4 << 20, 's'), {"steps", "recipe"}), "");
  EXPECT_EQ(nearest("stpes", {"steps", "recipe"}), "steps");
}

}  // namespace
}  // namespace hb::common
