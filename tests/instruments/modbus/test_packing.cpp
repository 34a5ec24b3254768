#include "hb/modbus/packing.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <limits>

namespace hb::modbus {
namespace {

TEST(Packing, Float32KnownBitPatternsHighWordFirst) {
  EXPECT_EQ(pack_float32(1.0f), (Words2{0x3F80, 0x0000}));  // the spec's reference pattern
  EXPECT_EQ(pack_float32(-2.5f), (Words2{0xC020, 0x0000}));
  EXPECT_EQ(pack_float32(100000.0f), (Words2{0x47C3, 0x5000}));
  EXPECT_EQ(pack_float32(0.1f), (Words2{0x3DCC, 0xCCCD}));  // both words non-zero
  EXPECT_EQ(unpack_float32(0x3F80, 0x0000), 1.0f);
  EXPECT_EQ(unpack_float32(0x47C3, 0x5000), 100000.0f);
  EXPECT_EQ(unpack_float32(0xC020, 0x0000), -2.5f);
  static_assert(pack_float32(1.0f)[0] == 0x3F80, "usable at compile time");
}

TEST(Packing, Float32RoundTripsEveryKind) {
  for (const float v :
       {0.0f, -0.0f, 1.0f, -2.5f, 100000.0f, -99999.5f, 1e-30f, 3.4e38f,
        std::numeric_limits<float>::denorm_min(), std::numeric_limits<float>::infinity()}) {
    const Words2 w = pack_float32(v);
    const float back = unpack_float32(w[0], w[1]);
    EXPECT_EQ(std::bit_cast<std::uint32_t>(back), std::bit_cast<std::uint32_t>(v)) << v;
  }
  const Words2 nan = pack_float32(std::numeric_limits<float>::quiet_NaN());
  EXPECT_TRUE(std::isnan(unpack_float32(nan[0], nan[1])));
}

TEST(Packing, Uint32HighWordFirst) {
  EXPECT_EQ(pack_uint32(0x12345678u), (Words2{0x1234, 0x5678}));
  EXPECT_EQ(pack_uint32(86400u), (Words2{0x0001, 0x5180}));
  EXPECT_EQ(unpack_uint32(0x1234, 0x5678), 0x12345678u);
  EXPECT_EQ(unpack_uint32(0xFFFF, 0xFFFF), 0xFFFFFFFFu);
}

TEST(Packing, Vec3IsThreeFloat32InAxisOrder) {
  const Words6 w = pack_vec3_float32({1.0, -2.5, 100000.0});
  EXPECT_EQ(w, (Words6{0x3F80, 0x0000, 0xC020, 0x0000, 0x47C3, 0x5000}));
  const instruments::Vec3 back = unpack_vec3_float32(w);
  EXPECT_EQ(back, (instruments::Vec3{1.0, -2.5, 100000.0}));
  const std::uint16_t short_block[4] = {};
  EXPECT_THROW(unpack_vec3_float32(short_block), std::invalid_argument);
}

TEST(Packing, String16TwoCharsPerRegisterHighByteFirstNulPadded) {
  const auto regs = pack_string16("VMS-12", 8);
  ASSERT_EQ(regs.size(), 8u);
  EXPECT_EQ(regs[0], 0x564D);  // 'V' 'M'
  EXPECT_EQ(regs[1], 0x532D);  // 'S' '-'
  EXPECT_EQ(regs[2], 0x3132);  // '1' '2'
  for (std::size_t i = 3; i < 8; ++i) EXPECT_EQ(regs[i], 0) << i;
  EXPECT_EQ(unpack_string16(regs), "VMS-12");

  EXPECT_EQ(pack_string16("ABC", 2), (std::vector<std::uint16_t>{0x4142, 0x4300}));
  EXPECT_EQ(unpack_string16(pack_string16("SIM-VMS12-0001", 8)), "SIM-VMS12-0001");
  EXPECT_EQ(unpack_string16(pack_string16("0123456789ABCDEF", 8)), "0123456789ABCDEF");
  EXPECT_THROW(pack_string16("0123456789ABCDEFG", 8), std::invalid_argument);
  const std::uint16_t early_nul[] = {0x4100, 0x4242};  // "A", then padding garbage ignored
  EXPECT_EQ(unpack_string16(early_nul), "A");
}

}  // namespace
}  // namespace hb::modbus
