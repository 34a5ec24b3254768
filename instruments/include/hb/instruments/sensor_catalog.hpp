#pragma once
// What each magnetometer model the bench supports offers, from its datasheet: the one place
// these facts live. The recipe checks, the driver, the simulator and the analysis (full
// scale) all read them from here.
#include <array>
#include <cstdint>
#include <string>
#include <string_view>

#include "hb/instruments/magnetometer.hpp"

namespace hb::instruments {

// The fastest rate at which a serial link carries a format without wrong readings.
struct LinkLimit {
  OutputFormat format;
  int baud;
  int max_rate_sps;
};

struct SensorModelFacts {
  std::array<std::string_view, 2> names;
  std::array<int, 10> rates_sps;  // the rates the sensor can be set to
  int factory_rate_sps;
  double nT_per_count;
  std::int32_t max_counts;  // ± full scale, in counts
  std::array<LinkLimit, 4> link_limits;
  std::array<int, 2> bauds;  // the serial link's, slowest first
  int factory_baud;
  // The temperatures the sensor is specified to work at: a chamber never takes it beyond.
  double operating_min_C;
  double operating_max_C;

  double full_scale_nT() const { return static_cast<double>(max_counts) * nT_per_count; }
  bool offers_rate(double rate_sps) const;
  bool offers_baud(int baud) const;
  // For messages: "10, 20, 25, 30, 40, 50, 60, 100, 123, 154" and "9600 or 19200".
  std::string rates_text() const;
  std::string bauds_text() const;
  // 0 for a baud the sensor does not use.
  int max_rate_sps(OutputFormat format, int baud) const;
  // Over every baud: what a recipe may ask for before the link's baud is known.
  int max_rate_sps(OutputFormat format) const;
};

// Honeywell HMR2300 (and its RS-232 variant HMR2300R).
inline constexpr SensorModelFacts kHmr2300{
    {"HMR2300", "HMR2300R"},
    {10, 20, 25, 30, 40, 50, 60, 100, 123, 154},  // `*ddR=nnn`
    20,
    100000.0 / 15000.0,  // 15 000 counts per gauss
    30000,               // ±2 G
    {{{OutputFormat::ascii, 9600, 30},
      {OutputFormat::ascii, 19200, 50},
      {OutputFormat::binary, 9600, 100},
      {OutputFormat::binary, 19200, 154}}},
    {9600, 19200},  // `*ddBR=S`, `*ddBR=F`
    9600,
    -40.0,  // operating temperature, −40 to +85 °C (datasheet)
    85.0,
};

// nullptr for a model the bench does not know.
const SensorModelFacts* find_sensor_model(std::string_view name);
// "HMR2300, HMR2300R", for messages.
std::string known_sensor_models();

}  // namespace hb::instruments
