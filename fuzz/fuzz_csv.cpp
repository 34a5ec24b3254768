// `bench correct` on arbitrary CSV text, with the identity calibration: InputError is its one
// documented failure. Beyond not crashing, a finding is a refusal whose message holds a
// control character (it must print as one line, whatever the file held), or a corrected
// output whose rows are not the input's records byte for byte with fields added.
#include <cstddef>
#include <cstdint>
#include <sstream>
#include <string>

#include "hb/analysis/correct.hpp"
#include "hb/common/csv.hpp"
#include "hb/common/errors.hpp"

namespace {

void check(bool ok) {
  if (!ok) __builtin_trap();
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const std::string text(reinterpret_cast<const char*>(data), size);
  static const auto identity =
      hb::calib::Calibration::affine(hb::calib::Vec3::Zero(), hb::calib::Mat3::Identity());
  std::istringstream in(text);
  std::ostringstream out;
  try {
    hb::analysis::correct_csv(in, "fuzz.csv", out, identity, nullptr, 200000.0);
  } catch (const hb::common::InputError& e) {
    for (const char c : std::string(e.what())) check(static_cast<unsigned char>(c) >= 0x20);
    return 0;
  }
  // Read again, the output has the input's records, each with its own bytes first.
  std::istringstream original(text), corrected(out.str());
  hb::common::CsvReader a(original, "in"), b(corrected, "out");
  check(b.header().raw.rfind(a.header().raw, 0) == 0);
  hb::common::CsvReader::Record ra, rb;
  while (a.next(ra)) {
    check(b.next(rb));
    check(rb.raw.rfind(ra.raw, 0) == 0);
  }
  check(!b.next(rb));
  return 0;
}
