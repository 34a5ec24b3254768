#pragma once
// HMR2300 protocol facts (spec/hmr2300-serial.md): command framing, scale, rates, link limits,
// lenient reply parsing and the magnetometer URI. Pure: no I/O, no transport headers.
#include <array>
#include <cstdint>
#include <optional>
#include <string>
#include <string_view>

#include "hb/instruments/magnetometer.hpp"

namespace hb::hmr2300 {

// The one raw-to-physical conversion of this driver.
constexpr double kNanoteslaPerCount = 100000.0 / 15000.0;  // datasheet: 15 000 counts per gauss
constexpr std::int32_t kMaxCounts = 30000;                 // datasheet: range ±2 G
constexpr char kCr = '\r';                                 // every command and reply ends with CR
constexpr char kEsc = '\x1b';                              // stops a stream, no reply
constexpr int kBroadcastId = 99;                           // `*99…` addresses every device
constexpr std::size_t kAsciiFrameBytes = 28;               // `SXX,XXX  SYY,YYY  SZZ,ZZZ  \r`
constexpr std::size_t kBinaryFrameBytes = 7;               // `XH XL YH YL ZH ZL \r`
// Rates the sensor offers, samples per second (datasheet `*ddR=nnn`).
constexpr std::array<int, 10> kRatesSps{10, 20, 25, 30, 40, 50, 60, 100, 123, 154};
constexpr int kFactoryRateSps = 20;

using Counts = std::array<std::int32_t, 3>;

instruments::Vec3 counts_to_nT(const Counts& counts);

bool is_supported_rate(int rate_sps);
// Highest rate the link carries without wrong readings (datasheet "Rates the link can carry"):
// ASCII 30 / 50 sps and binary 100 / 154 sps at 9600 / 19200 baud. 0 for an unknown baud.
int max_rate_sps(instruments::OutputFormat format, int baud);

// `*ddBODY\r` with dd the two-digit device id (00-98, or 99 for all devices).
std::string command(int device_id, std::string_view body);
inline std::string escape_command() { return std::string(1, kEsc); }

// Lenient readers for the [?] replies: `SER#_1234`, `S/W_vers:_1.0` and variants with other
// prefixes or spacing. Return the bare value, empty when nothing is left.
std::string serial_from_reply(std::string_view reply);
std::string firmware_from_reply(std::string_view reply);

// `hmr2300:///dev/ttyUSB0?baud=9600&id=00` (spec/product.md). Throws InstrumentError
// (operation "parse URI") naming the offending part.
struct Hmr2300Uri {
  std::string path;
  int baud = 9600;
  int device_id = 0;
};
Hmr2300Uri parse_uri(std::string_view uri);

}  // namespace hb::hmr2300
