#pragma once
// Register packing of docs/protocols/coil-controller-modbus.md "Transport": float32 and uint32 in
// two registers, high word first (ABCD); strings 2 ASCII chars per register, high byte first,
// NUL-padded. Done here rather than with libmodbus 3.1.6's modbus_set_float_abcd, which packs
// wrongly (the spec's note). Pure functions, no transport headers.
#include <array>
#include <bit>
#include <cstddef>
#include <cstdint>
#include <span>
#include <stdexcept>
#include <string>
#include <string_view>
#include <vector>

#include "hb/instruments/types.hpp"

namespace hb::modbus {

using Words2 = std::array<std::uint16_t, 2>;
using Words6 = std::array<std::uint16_t, 6>;

constexpr Words2 pack_uint32(std::uint32_t value) {
  return {static_cast<std::uint16_t>(value >> 16), static_cast<std::uint16_t>(value & 0xFFFFu)};
}

constexpr std::uint32_t unpack_uint32(std::uint16_t high, std::uint16_t low) {
  return (static_cast<std::uint32_t>(high) << 16) | low;
}

// std::bit_cast is the constexpr form of memcpy-to-uint32: the IEEE-754 bits, unchanged.
constexpr Words2 pack_float32(float value) {
  return pack_uint32(std::bit_cast<std::uint32_t>(value));
}

constexpr float unpack_float32(std::uint16_t high, std::uint16_t low) {
  return std::bit_cast<float>(unpack_uint32(high, low));
}

// Three float32 (x, y, z) in six registers, as the setpoint and readback blocks hold them.
constexpr Words6 pack_vec3_float32(const instruments::Vec3& v) {
  Words6 out{};
  for (std::size_t axis = 0; axis < 3; ++axis) {
    const Words2 w = pack_float32(static_cast<float>(v[axis]));
    out[2 * axis] = w[0];
    out[2 * axis + 1] = w[1];
  }
  return out;
}

// `regs` must hold at least six registers.
inline instruments::Vec3 unpack_vec3_float32(std::span<const std::uint16_t> regs) {
  if (regs.size() < 6) throw std::invalid_argument("unpack_vec3_float32: needs 6 registers");
  return {unpack_float32(regs[0], regs[1]), unpack_float32(regs[2], regs[3]),
          unpack_float32(regs[4], regs[5])};
}

// `text` in `registers` registers; throws std::invalid_argument if it does not fit.
inline std::vector<std::uint16_t> pack_string16(std::string_view text, std::size_t registers) {
  if (text.size() > 2 * registers) {
    throw std::invalid_argument("pack_string16: \"" + std::string(text) + "\" longer than " +
                                std::to_string(2 * registers) + " chars");
  }
  std::vector<std::uint16_t> out(registers, 0);
  for (std::size_t i = 0; i < text.size(); ++i) {
    const auto byte = static_cast<std::uint16_t>(static_cast<unsigned char>(text[i]));
    out[i / 2] |= (i % 2 == 0) ? static_cast<std::uint16_t>(byte << 8) : byte;
  }
  return out;
}

// Stops at the first NUL (the padding).
inline std::string unpack_string16(std::span<const std::uint16_t> regs) {
  std::string out;
  for (const std::uint16_t r : regs) {
    for (const unsigned shift : {8u, 0u}) {
      const char c = static_cast<char>((r >> shift) & 0xFFu);
      if (c == '\0') return out;
      out.push_back(c);
    }
  }
  return out;
}

}  // namespace hb::modbus
