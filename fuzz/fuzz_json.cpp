// The JSON reader every document goes through (recipes, configurations, calibration
// documents, the station's request bodies), on arbitrary text, under the default limits and
// under small ones the fuzzer reaches quickly. JsonError is its one documented failure. Beyond
// not crashing, a finding is: a document deeper, or with more values, than its limits; one that
// does not survive being written out and read back; a refusal whose message holds a control
// character or a byte that is not UTF-8 (a message must print as one clean line).
#include <algorithm>
#include <cstddef>
#include <cstdint>
#include <string>
#include <utility>
#include <vector>

#include "hb/common/json_reader.hpp"

namespace {

using hb::common::Json;
using hb::common::JsonError;
using hb::common::JsonLimits;

void check(bool ok) {
  if (!ok) __builtin_trap();
}

struct Shape {
  std::size_t depth = 0, values = 0;
};

// Walked with an explicit stack, as the reader does, so the check itself cannot overflow.
Shape shape_of(const Json& root) {
  Shape s;
  std::vector<std::pair<const Json*, std::size_t>> open{{&root, 0}};
  while (!open.empty()) {
    const auto [j, depth] = open.back();
    open.pop_back();
    ++s.values;
    if (!j->is_structured()) continue;
    s.depth = std::max(s.depth, depth + 1);
    for (const auto& child : *j) open.emplace_back(&child, depth + 1);
  }
  return s;
}

bool clean_message(const std::string& m) {
  for (std::size_t i = 0; i < m.size(); ++i) {
    const auto b = static_cast<unsigned char>(m[i]);
    if (b < 0x20 || b == 0x7F) return false;
    if (b < 0x80) continue;
    std::size_t len = b >= 0xF0 ? 4 : b >= 0xE0 ? 3 : b >= 0xC2 ? 2 : 0;
    if (len == 0 || i + len > m.size()) return false;
    for (std::size_t k = 1; k < len; ++k)
      if ((static_cast<unsigned char>(m[i + k]) & 0xC0) != 0x80) return false;
    i += len - 1;
  }
  return true;
}

void run(const std::string& text, const JsonLimits& limits) {
  try {
    const Json j = hb::common::parse_json(text, "fuzz.json", limits);
    const Shape s = shape_of(j);
    check(s.depth <= limits.max_depth);
    check(s.values <= limits.max_values);
    // What the bench writes of a document (a stored configuration) it must read back the same.
    const std::string again = j.dump();
    if (again.size() <= limits.max_bytes)
      check(hb::common::parse_json(again, "again", limits) == j);
  } catch (const JsonError& e) {
    check(clean_message(e.what()));
  }
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const std::string text(reinterpret_cast<const char*>(data), size);
  run(text, JsonLimits{});
  JsonLimits small;
  small.max_depth = 8;
  small.max_values = 64;
  small.max_bytes = 1024;
  run(text, small);
  return 0;
}
