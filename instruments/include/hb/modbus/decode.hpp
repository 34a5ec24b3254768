#pragma once
// Register blocks of docs/protocols/coil-controller-modbus.md into device meaning: status (IR
// 18-20) and identity (IR 23-39). Pure functions, separate from the driver so any register content
// can be fuzzed without a transport.
#include <cstddef>
#include <cstdint>
#include <span>
#include <stdexcept>
#include <string>

#include "hb/instruments/coil_controller.hpp"
#include "hb/instruments/types.hpp"
#include "hb/modbus/packing.hpp"
#include "hb/modbus/register_map.hpp"

namespace hb::modbus {

inline constexpr int kStatusRegisters = addr(Input::server_heartbeat) + 1 - addr(Input::status);
inline constexpr int kIdentityRegisters =
    addr(Input::serial) + kStringRegisters - addr(Input::protocol_version);

// IR 23 is major·256 + minor: "1.0".
inline std::string protocol_version_text(std::uint16_t version) {
  return std::to_string(version >> 8) + "." + std::to_string(version & 0xFFu);
}

inline bool protocol_supported(std::uint16_t version) { return (version >> 8) == kProtocolMajor; }

// `regs` is IR 18-20 (status, faults, server heartbeat); throws std::invalid_argument if
// shorter.
inline instruments::CoilStatus decode_status(std::span<const std::uint16_t> regs) {
  if (regs.size() < static_cast<std::size_t>(kStatusRegisters)) {
    throw std::invalid_argument("decode_status: needs 3 registers");
  }
  const std::uint16_t s = regs[0];
  instruments::CoilStatus out;
  out.output_on = (s & kStatusOutputOn) != 0;
  out.settled = (s & kStatusSettled) != 0;
  out.ramping = (s & kStatusRamping) != 0;
  out.remote = (s & kStatusRemote) != 0;
  out.interlock_ok = (s & kStatusInterlockOk) != 0;
  out.any_fault = (s & kStatusAnyFault) != 0;
  out.faults = regs[1];
  out.server_heartbeat = regs[2];
  return out;
}

// `regs` is IR 23-39; throws std::invalid_argument if shorter. The protocol version is not
// checked here (protocol_supported): the driver refuses it with its own error.
inline instruments::Identity decode_identity(std::span<const std::uint16_t> regs) {
  if (regs.size() < static_cast<std::size_t>(kIdentityRegisters)) {
    throw std::invalid_argument("decode_identity: needs 17 registers");
  }
  const auto model_at =
      static_cast<std::size_t>(addr(Input::model) - addr(Input::protocol_version));
  const auto serial_at =
      static_cast<std::size_t>(addr(Input::serial) - addr(Input::protocol_version));
  return {unpack_string16(regs.subspan(model_at, kStringRegisters)),
          unpack_string16(regs.subspan(serial_at, kStringRegisters)),
          "protocol " + protocol_version_text(regs[0])};
}

}  // namespace hb::modbus
