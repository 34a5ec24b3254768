#pragma once
// The HMR2300 driver on a serial port (docs/protocols/hmr2300.md). The transport (Boost.Asio)
// stays in the implementation, so users of this header never see it.
//
// A driver thread reads the port continuously, parses frames and stamps every reading with the
// injected Clock when the read that completed its frame returns. read() hands out the queued
// readings oldest first (at most 4096 are kept), including those that arrived between two
// calls, so a dwell read in batches has no holes; the caller drops readings it does not want
// (a settle's) by their timestamp. Bad frames are counted in counters(), not returned. I/O
// deadlines (reply and read timeouts) are real time because the link is.
#include <memory>
#include <string>
#include <string_view>

#include "hb/instruments/clock.hpp"
#include "hb/instruments/magnetometer.hpp"

namespace hb::hmr2300 {

struct Hmr2300Options {
  double reply_timeout_s = 0.5;  // a reply comes ~2 ms after the CR (datasheet)
  int retries = 1;               // extra attempts after a missing or wrong reply
};

class Hmr2300 final : public instruments::Magnetometer {
 public:
  // Opens the port at `baud` (one the sensor catalog lists), 8N1, no flow control. `device_id`
  // is dd of `*dd…` (00-98). Throws InstrumentError when the port cannot be opened.
  Hmr2300(const std::string& device_path, int baud, int device_id, instruments::Clock& clock,
          Hmr2300Options options = {});
  // `hmr2300:///dev/ttyX?baud=9600&id=00`
  static std::unique_ptr<Hmr2300> from_uri(std::string_view uri, instruments::Clock& clock,
                                           Hmr2300Options options = {});
  ~Hmr2300() override;

  // {"HMR2300", `*dd#` serial, `*ddF` firmware}. A binary stream is paused around the queries.
  instruments::Identity identify() override;
  // Validates rate and format against the sensor and the link (InstrumentError, nothing sent),
  // then Esc and, each after `*ddWE` → OK: format, rate, zero off, average off.
  void configure(const instruments::MagnetometerSettings& settings) override;
  // `*ddC`. The first 3 readings of the first stream after construction or power_cycled() are
  // marked invalid: the sensor has just had its power-up set/reset pulse.
  void start_stream() override;
  // Esc, then waits until the line is quiet (bounded) and discards what arrived.
  void stop_stream() override;
  // The next `n` readings in order; throws InstrumentError(transient) when `timeout_s` passes
  // without a reading (the deadline restarts at every reading), InstrumentError when no
  // stream is running.
  std::vector<instruments::MagSample> read(std::size_t n, double timeout_s) override;
  // Forgets stream state and flushes input; configure() then starts from factory settings.
  void power_cycled() override;
  instruments::MagnetometerCounters counters() const override;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace hb::hmr2300
