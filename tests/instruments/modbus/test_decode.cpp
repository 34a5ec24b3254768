#include "hb/modbus/decode.hpp"

#include <gtest/gtest.h>

#include <stdexcept>
#include <vector>

namespace hb::modbus {
namespace {

TEST(Decode, StatusBitsFaultWordAndServerHeartbeat) {
  static_assert(kStatusRegisters == 3, "IR 18-20 in one request");
  const std::uint16_t regs[] = {kStatusOutputOn | kStatusInterlockOk | kStatusAnyFault, 0x0021,
                                0xFFFE};
  const instruments::CoilStatus s = decode_status(regs);
  EXPECT_TRUE(s.output_on);
  EXPECT_FALSE(s.settled);
  EXPECT_FALSE(s.ramping);
  EXPECT_FALSE(s.remote);
  EXPECT_TRUE(s.interlock_ok);
  EXPECT_TRUE(s.any_fault);
  EXPECT_EQ(s.faults, 0x0021);
  EXPECT_EQ(s.server_heartbeat, 0xFFFE);
  const std::uint16_t short_block[2] = {};
  EXPECT_THROW(decode_status(short_block), std::invalid_argument);
}

TEST(Decode, IdentityFromInputRegisters23To39) {
  std::vector<std::uint16_t> regs{0x0102};
  for (const char* s : {"VMS-12", "SIM-VMS12-0001"}) {
    const auto w = pack_string16(s, kStringRegisters);
    regs.insert(regs.end(), w.begin(), w.end());
  }
  ASSERT_EQ(regs.size(), static_cast<std::size_t>(kIdentityRegisters));
  const instruments::Identity id = decode_identity(regs);
  EXPECT_EQ(id.model, "VMS-12");
  EXPECT_EQ(id.serial, "SIM-VMS12-0001");
  EXPECT_EQ(id.firmware, "protocol 1.2");
  EXPECT_TRUE(protocol_supported(0x0102));
  EXPECT_FALSE(protocol_supported(0x0200));
  regs.pop_back();
  EXPECT_THROW(decode_identity(regs), std::invalid_argument);
}

}  // namespace
}  // namespace hb::modbus
