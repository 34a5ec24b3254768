#pragma once
// HMR2300 protocol facts (docs/protocols/hmr2300.md): command framing, scale, rates, link limits,
// lenient reply parsing and the magnetometer URI. Pure: no I/O, no transport headers.
#include <array>
#include <cstdint>
#include <optional>
#include <string>
#include <string_view>

#include "hb/common/uri.hpp"
#include "hb/instruments/magnetometer.hpp"
#include "hb/instruments/sensor_catalog.hpp"

namespace hb::hmr2300 {

// The one raw-to-physical conversion of this driver.
constexpr double kNanoteslaPerCount = instruments::kHmr2300.nT_per_count;
constexpr std::int32_t kMaxCounts = instruments::kHmr2300.max_counts;
constexpr char kCr = '\r';                    // every command and reply ends with CR
constexpr char kEsc = '\x1b';                 // stops a stream, no reply
constexpr int kBroadcastId = 99;              // `*99…` addresses every device
constexpr std::size_t kAsciiFrameBytes = 28;  // `SXX,XXX  SYY,YYY  SZZ,ZZZ  \r`
constexpr std::size_t kBinaryFrameBytes = 7;  // `XH XL YH YL ZH ZL \r`
constexpr auto kRatesSps = instruments::kHmr2300.rates_sps;
constexpr int kFactoryRateSps = instruments::kHmr2300.factory_rate_sps;

using Counts = std::array<std::int32_t, 3>;

instruments::Vec3 counts_to_nT(const Counts& counts);

inline bool is_supported_rate(int rate_sps) { return instruments::kHmr2300.offers_rate(rate_sps); }
// Highest rate the link carries without wrong readings (datasheet "Rates the link can carry",
// in the sensor catalog). 0 for an unknown baud.
inline int max_rate_sps(instruments::OutputFormat format, int baud) {
  return instruments::kHmr2300.max_rate_sps(format, baud);
}

// `*ddBODY\r` with dd the two-digit device id (00-98, or 99 for all devices).
std::string command(int device_id, std::string_view body);
inline std::string escape_command() { return std::string(1, kEsc); }

// Lenient readers for the [?] replies: `SER#_1234`, `S/W_vers:_1.0` and variants with other
// prefixes or spacing. Return the bare value, empty when nothing is left.
std::string serial_from_reply(std::string_view reply);
std::string firmware_from_reply(std::string_view reply);

// `hmr2300:///dev/ttyUSB0?baud=9600&id=00`. Throws common::UriError naming the offending part.
struct Hmr2300Uri {
  std::string path;
  int baud = instruments::kHmr2300.factory_baud;
  int device_id = 0;
};
Hmr2300Uri parse_uri(std::string_view uri);

}  // namespace hb::hmr2300
