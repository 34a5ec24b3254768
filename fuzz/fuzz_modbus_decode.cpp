// The coil controller's register decoding on arbitrary register contents: what a
// Modbus response's payload becomes once libmodbus has framed it. Input bytes are registers,
// high byte first. Besides the sanitizers it checks that packing inverts unpacking exactly
// and that decoded strings and bits are what the registers hold.
#include <bit>
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <span>
#include <stdexcept>
#include <string>
#include <vector>

#include "hb/instruments/coil_controller.hpp"
#include "hb/modbus/decode.hpp"
#include "hb/modbus/packing.hpp"

namespace {

namespace mb = hb::modbus;

[[noreturn]] void fail(const char* what) {
  std::fprintf(stderr, "fuzz_modbus_decode: invariant broken: %s\n", what);
  std::abort();
}

void check_words(std::span<const std::uint16_t> regs) {
  for (std::size_t i = 0; i + 1 < regs.size(); ++i) {
    const mb::Words2 w{regs[i], regs[i + 1]};
    if (mb::pack_uint32(mb::unpack_uint32(w[0], w[1])) != w) fail("uint32 round trip");
    // Bits, not values: a NaN must come back with its payload.
    if (mb::pack_float32(mb::unpack_float32(w[0], w[1])) != w) fail("float32 round trip");
  }
}

void check_vec3(std::span<const std::uint16_t> regs) {
  try {
    const hb::instruments::Vec3 v = mb::unpack_vec3_float32(regs);
    if (regs.size() < 6) fail("vec3 accepted a short block");
    for (std::size_t axis = 0; axis < 3; ++axis) {
      const float f = mb::unpack_float32(regs[2 * axis], regs[2 * axis + 1]);
      const auto back = static_cast<float>(v[axis]);
      // Widening to double quiets a signalling NaN, so a NaN need only stay a NaN.
      const bool same = std::isnan(f)
                            ? std::isnan(back)
                            : std::bit_cast<std::uint32_t>(back) == std::bit_cast<std::uint32_t>(f);
      if (!same) fail("vec3 axis differs from its float32");
    }
  } catch (const std::invalid_argument&) {
    if (regs.size() >= 6) fail("vec3 refused a full block");
  }
}

void check_string(std::span<const std::uint16_t> regs) {
  const std::string s = mb::unpack_string16(regs);
  if (s.size() > 2 * regs.size()) fail("string longer than its registers");
  if (s.find('\0') != std::string::npos) fail("string holds a NUL");
  // Re-packing gives the registers up to the first NUL, then padding.
  const std::vector<std::uint16_t> again = mb::pack_string16(s, regs.size());
  if (mb::unpack_string16(again) != s) fail("string round trip");
}

void check_status(std::span<const std::uint16_t> regs) {
  try {
    const hb::instruments::CoilStatus st = mb::decode_status(regs);
    if (regs.size() < static_cast<std::size_t>(mb::kStatusRegisters)) {
      fail("status accepted a short block");
    }
    if (st.output_on != ((regs[0] & mb::kStatusOutputOn) != 0) ||
        st.any_fault != ((regs[0] & mb::kStatusAnyFault) != 0) || st.faults != regs[1] ||
        st.server_heartbeat != regs[2]) {
      fail("status bits");
    }
    if (hb::instruments::describe_faults(st.faults).empty()) fail("empty fault description");
  } catch (const std::invalid_argument&) {
    if (regs.size() >= static_cast<std::size_t>(mb::kStatusRegisters)) {
      fail("status refused a full block");
    }
  }
}

void check_identity(std::span<const std::uint16_t> regs) {
  try {
    const hb::instruments::Identity id = mb::decode_identity(regs);
    if (regs.size() < static_cast<std::size_t>(mb::kIdentityRegisters)) {
      fail("identity accepted a short block");
    }
    const std::size_t max_chars = 2 * mb::kStringRegisters;
    if (id.model.size() > max_chars || id.serial.size() > max_chars) fail("identity string size");
    if (id.firmware != "protocol " + mb::protocol_version_text(regs[0])) fail("identity version");
  } catch (const std::invalid_argument&) {
    if (regs.size() >= static_cast<std::size_t>(mb::kIdentityRegisters)) {
      fail("identity refused a full block");
    }
  }
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  std::vector<std::uint16_t> regs(size / 2);
  for (std::size_t i = 0; i < regs.size(); ++i) {
    regs[i] = static_cast<std::uint16_t>((data[2 * i] << 8) | data[2 * i + 1]);
  }
  const std::span<const std::uint16_t> all(regs);
  check_words(all);
  check_vec3(all);
  check_string(all);
  check_status(all);
  check_identity(all);
  return 0;
}
