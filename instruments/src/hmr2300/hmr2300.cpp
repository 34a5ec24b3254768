// The only translation unit of the HMR2300 code that includes Boost.Asio (it compiles slowly).
#include "hb/hmr2300/hmr2300.hpp"

#include <termios.h>

#include <algorithm>
#include <boost/asio/executor_work_guard.hpp>
#include <boost/asio/io_context.hpp>
#include <boost/asio/post.hpp>
#include <boost/asio/serial_port.hpp>
#include <boost/asio/steady_timer.hpp>
#include <boost/asio/write.hpp>
#include <cctype>
#include <chrono>
#include <cmath>
#include <condition_variable>
#include <deque>
#include <mutex>
#include <optional>
#include <thread>

#include "hb/hmr2300/frame_parser.hpp"
#include "hb/hmr2300/protocol.hpp"
#include "hb/instruments/sensor_catalog.hpp"

namespace hb::hmr2300 {

namespace asio = boost::asio;
using instruments::InstrumentError;
using instruments::OutputFormat;
using Steady = std::chrono::steady_clock;

namespace {

constexpr const char* kInstrument = "HMR2300";
constexpr int kInvalidAfterPowerUp = 3;  // datasheet: 3 readings after a set/reset pulse
constexpr std::size_t kMaxQueuedReadings = 4096;
constexpr std::size_t kMaxQueuedReplies = 64;
// stop_stream(): the line is quiet for longer than one ASCII frame at the slowest baud (28
// bytes of 10 bits at 9600 baud: 29 ms) once the stream has ended.
constexpr auto kQuiet = std::chrono::milliseconds(50);
static_assert(static_cast<long long>(kAsciiFrameBytes) * 10 * 1000 /
                  instruments::kHmr2300.bauds.front() <
              static_cast<long long>(kQuiet.count()));
constexpr auto kReadRetry = std::chrono::milliseconds(100);  // after an I/O error on the port

Steady::duration to_duration(double s) {
  if (!(s > 0.0)) return Steady::duration::zero();
  return std::chrono::duration_cast<Steady::duration>(std::chrono::duration<double>(s));
}

bool iequals(std::string_view a, std::string_view b) {
  return a.size() == b.size() && std::equal(a.begin(), a.end(), b.begin(), [](char x, char y) {
           return std::toupper(static_cast<unsigned char>(x)) ==
                  std::toupper(static_cast<unsigned char>(y));
         });
}

bool is_refusal(std::string_view reply) {
  return iequals(reply, "Re-Enter") || iequals(reply, "WE_OFF");
}

std::string printable(std::string_view body) {
  std::string out;
  for (char c : body) out += c == kEsc ? std::string("<Esc>") : std::string(1, c);
  return out;
}

}  // namespace

struct Hmr2300::Impl {
  Impl(const std::string& path, int baud_in, int id, instruments::Clock& clock_in,
       Hmr2300Options opts)
      : clock(clock_in), options(opts), baud(baud_in), device_id(id) {
    if (!instruments::kHmr2300.offers_baud(baud)) {
      throw InstrumentError(
          kInstrument, "open " + path,
          "baud must be " + instruments::kHmr2300.bauds_text() + ", got " + std::to_string(baud));
    }
    if (device_id < 0 || device_id > 98) {
      throw InstrumentError(kInstrument, "open " + path,
                            "device id must be 00-98, got " + std::to_string(device_id));
    }
    try {
      port.open(path);
      port.set_option(asio::serial_port::baud_rate(static_cast<unsigned>(baud)));
      port.set_option(asio::serial_port::character_size(8));
      port.set_option(asio::serial_port::parity(asio::serial_port::parity::none));
      port.set_option(asio::serial_port::stop_bits(asio::serial_port::stop_bits::one));
      port.set_option(asio::serial_port::flow_control(asio::serial_port::flow_control::none));
    } catch (const boost::system::system_error& e) {
      throw InstrumentError(kInstrument, "open " + path, e.code().message());
    }
    // Whatever the sensor sent before we were here belongs to nobody.
    ::tcflush(port.native_handle(), TCIFLUSH);
    asio::post(io, [this] { start_read(); });
    thread = std::thread([this] { io.run(); });
  }

  // Stopping the io_context abandons the pending async read: nothing blocks in a read call.
  ~Impl() {
    io.stop();
    thread.join();
  }

  // ---- driver thread ----
  void start_read() {
    port.async_read_some(asio::buffer(rx), [this](const boost::system::error_code& ec,
                                                  std::size_t n) { on_read(ec, n); });
  }

  void on_read(const boost::system::error_code& ec, std::size_t n) {
    if (ec == asio::error::operation_aborted) return;
    if (ec) {
      {
        std::lock_guard lock(mutex);
        last_error = ec.message();
      }
      retry_timer.expires_after(kReadRetry);
      retry_timer.async_wait([this](const boost::system::error_code& timer_ec) {
        if (!timer_ec) start_read();
      });
      return;
    }
    const double t_s = clock.now_s();
    {
      std::lock_guard lock(mutex);
      last_rx = Steady::now();
      events.clear();
      parser.feed(std::string_view(rx.data(), n), events);
      for (ParserEvent& ev : events) {
        if (ev.kind == ParserEvent::Kind::text) {
          replies.push_back(std::move(ev.text));
          if (replies.size() > kMaxQueuedReplies) replies.pop_front();
        } else if (streaming) {
          instruments::MagSample s;
          s.t_s = t_s;
          s.raw = ev.counts;
          s.field_nT = counts_to_nT(ev.counts);
          s.valid = invalid_left == 0;
          if (invalid_left > 0) --invalid_left;
          readings.push_back(s);
          if (readings.size() > kMaxQueuedReadings) readings.pop_front();
        }
      }
    }
    cv.notify_all();
    start_read();
  }

  // ---- caller thread ----
  struct WriteOp {
    std::string bytes;
    bool done = false;
    boost::system::error_code ec;
  };

  void write(const std::string& bytes, const std::string& op) {
    auto w = std::make_shared<WriteOp>();
    w->bytes = bytes;
    asio::post(io, [this, w] {
      asio::async_write(port, asio::buffer(w->bytes),
                        [this, w](const boost::system::error_code& ec, std::size_t) {
                          {
                            std::lock_guard lock(mutex);
                            w->done = true;
                            w->ec = ec;
                          }
                          cv.notify_all();
                        });
    });
    std::unique_lock lock(mutex);
    const auto deadline = Steady::now() + to_duration(options.reply_timeout_s);
    if (!cv.wait_until(lock, deadline, [&] { return w->done; })) {
      throw InstrumentError(kInstrument, op, "write of '" + printable(bytes) + "' timed out", true);
    }
    if (w->ec) {
      throw InstrumentError(kInstrument, op,
                            "write of '" + printable(bytes) + "': " + w->ec.message(), true);
    }
  }

  // One command and its first reply line; nullopt when none arrives within the reply timeout.
  std::optional<std::string> exchange(std::string_view body, const std::string& op) {
    {
      std::lock_guard lock(mutex);
      replies.clear();
    }
    write(command(device_id, body), op);
    std::unique_lock lock(mutex);
    const auto deadline = Steady::now() + to_duration(options.reply_timeout_s);
    if (!cv.wait_until(lock, deadline, [&] { return !replies.empty(); })) return std::nullopt;
    std::string reply = std::move(replies.front());
    replies.pop_front();
    return reply;
  }

  [[noreturn]] void fail(const std::string& op, std::string_view body,
                         const std::optional<std::string>& last_reply) {
    std::string cmd = command(device_id, body);
    cmd.pop_back();  // the CR
    const int attempts = 1 + std::max(0, options.retries);
    if (last_reply) {
      throw InstrumentError(kInstrument, op,
                            cmd + " answered '" + *last_reply + "' after " +
                                std::to_string(attempts) + " attempt(s)");
    }
    throw InstrumentError(kInstrument, op,
                          "no reply to " + cmd + " within " +
                              std::to_string(options.reply_timeout_s) + " s (" +
                              std::to_string(attempts) + " attempt(s))",
                          true);
  }

  std::string query(std::string_view body, const std::string& op) {
    std::optional<std::string> last;
    for (int attempt = 0; attempt <= std::max(0, options.retries); ++attempt) {
      last = exchange(body, op);
      if (last && !is_refusal(*last)) return *last;
    }
    fail(op, body, last);
  }

  // Drivers disagree on which commands need write enable, so every configuration command gets
  // its own `*ddWE` → OK first (docs/protocols/hmr2300.md).
  void write_enabled(std::string_view body, std::string_view expected, const std::string& op) {
    std::optional<std::string> last;
    std::string_view failed = body;
    for (int attempt = 0; attempt <= std::max(0, options.retries); ++attempt) {
      last = exchange("WE", op);
      if (!last || !iequals(*last, "OK")) {
        failed = "WE";
        continue;
      }
      last = exchange(body, op);
      failed = body;
      if (last && iequals(*last, expected)) return;
    }
    fail(op, failed, last);
  }

  void stop_and_drain() {
    {
      std::lock_guard lock(mutex);
      streaming = false;
      readings.clear();
    }
    write(escape_command(), "stop stream");
    std::unique_lock lock(mutex);
    const auto sent = Steady::now();
    const auto deadline = sent + to_duration(options.reply_timeout_s);
    while (true) {
      const auto quiet_at = std::max(last_rx, sent) + kQuiet;
      const auto now = Steady::now();
      if (now >= quiet_at || now >= deadline) break;
      cv.wait_until(lock, std::min(quiet_at, deadline));
    }
    parser.set_mode(FrameParser::Mode::ascii);
    readings.clear();
    replies.clear();
  }

  instruments::Clock& clock;
  const Hmr2300Options options;
  const int baud;
  const int device_id;

  asio::io_context io;
  asio::serial_port port{io};
  asio::steady_timer retry_timer{io};
  std::array<char, 1024> rx{};
  std::thread thread;

  mutable std::mutex mutex;  // guards everything below
  std::condition_variable cv;
  FrameParser parser;
  std::vector<ParserEvent> events;
  std::deque<instruments::MagSample> readings;
  std::deque<std::string> replies;
  Steady::time_point last_rx{};
  std::string last_error;
  bool streaming = false;
  int invalid_left = 0;
  bool fresh = true;  // no stream since construction or the last power cycle
  OutputFormat format = OutputFormat::ascii;
};

Hmr2300::Hmr2300(const std::string& device_path, int baud, int device_id, instruments::Clock& clock,
                 Hmr2300Options options)
    : impl_(std::make_unique<Impl>(device_path, baud, device_id, clock, options)) {}

std::unique_ptr<Hmr2300> Hmr2300::from_uri(std::string_view uri, instruments::Clock& clock,
                                           Hmr2300Options options) {
  const Hmr2300Uri u = parse_uri(uri);
  return std::make_unique<Hmr2300>(u.path, u.baud, u.device_id, clock, options);
}

Hmr2300::~Hmr2300() = default;

instruments::Identity Hmr2300::identify() {
  bool streaming = false;
  bool resume = false;
  {
    std::lock_guard lock(impl_->mutex);
    streaming = impl_->streaming;
    resume = streaming && impl_->format == OutputFormat::binary;
  }
  // Replies cannot be told from binary frames, so a binary stream pauses; ASCII replies are
  // recognised between readings. A sensor this driver did not start may still be streaming
  // (binary, from an earlier session): Esc first, so its frames are not taken as the reply.
  if (resume || !streaming) stop_stream();
  const std::string serial_reply = impl_->query("#", "read serial");
  const std::string firmware_reply = impl_->query("F", "read firmware");
  if (resume) start_stream();
  instruments::Identity id;
  id.model = "HMR2300";
  id.serial = serial_from_reply(serial_reply);
  id.firmware = firmware_from_reply(firmware_reply);
  if (id.serial.empty()) {
    throw InstrumentError(kInstrument, "read serial", "no serial in reply '" + serial_reply + "'");
  }
  return id;
}

void Hmr2300::configure(const instruments::MagnetometerSettings& settings) {
  const double rate_hz = settings.rate_hz;
  const long rate = std::isfinite(rate_hz) ? std::lround(rate_hz) : 0;
  if (std::abs(rate_hz - static_cast<double>(rate)) > 1e-9 ||
      !is_supported_rate(static_cast<int>(rate))) {
    throw InstrumentError(kInstrument, "configure",
                          "rate " + std::to_string(rate_hz) + " sps is not one of " +
                              instruments::kHmr2300.rates_text());
  }
  const int max_rate = max_rate_sps(settings.format, impl_->baud);
  if (rate > max_rate) {
    throw InstrumentError(kInstrument, "configure",
                          std::string(instruments::to_string(settings.format)) + " at " +
                              std::to_string(rate) + " sps exceeds what " +
                              std::to_string(impl_->baud) + " baud carries (" +
                              std::to_string(max_rate) + " sps): readings would be wrong");
  }
  // Esc first: the sensor may still stream from an earlier session.
  impl_->stop_and_drain();
  const bool binary = settings.format == OutputFormat::binary;
  impl_->write_enabled(binary ? "B" : "A", binary ? "BINARY_ON" : "ASCII_ON", "set format");
  impl_->write_enabled("R=" + std::to_string(rate), "OK", "set rate");
  // Datasheet: leave zero offset and running average off for calibration.
  impl_->write_enabled("ZF", "ZERO_OFF", "zero offset off");
  impl_->write_enabled("VF", "AVG_OFF", "running average off");
  std::lock_guard lock(impl_->mutex);
  impl_->format = settings.format;
}

void Hmr2300::start_stream() {
  {
    std::lock_guard lock(impl_->mutex);
    impl_->readings.clear();
    impl_->parser.set_mode(impl_->format == OutputFormat::binary ? FrameParser::Mode::binary
                                                                 : FrameParser::Mode::ascii);
    if (impl_->fresh) impl_->invalid_left = kInvalidAfterPowerUp;
    impl_->fresh = false;
    impl_->streaming = true;
  }
  try {
    impl_->write(command(impl_->device_id, "C"), "start stream");
  } catch (const InstrumentError&) {
    std::lock_guard lock(impl_->mutex);
    impl_->streaming = false;
    impl_->parser.set_mode(FrameParser::Mode::ascii);
    throw;
  }
}

void Hmr2300::stop_stream() { impl_->stop_and_drain(); }

std::vector<instruments::MagSample> Hmr2300::read(std::size_t n, double timeout_s) {
  std::vector<instruments::MagSample> out;
  out.reserve(n);
  std::unique_lock lock(impl_->mutex);
  if (!impl_->streaming) {
    throw InstrumentError(kInstrument, "read", "no stream running (start_stream() first)");
  }
  auto deadline = Steady::now() + to_duration(timeout_s);
  while (out.size() < n) {
    if (!impl_->cv.wait_until(lock, deadline, [&] { return !impl_->readings.empty(); })) {
      std::string detail = "no reading within " + std::to_string(timeout_s) + " s (" +
                           std::to_string(out.size()) + " of " + std::to_string(n) + ")";
      if (!impl_->last_error.empty()) detail += "; last I/O error: " + impl_->last_error;
      throw InstrumentError(kInstrument, "read", detail, true);
    }
    const instruments::MagSample s = impl_->readings.front();
    impl_->readings.pop_front();
    out.push_back(s);
    deadline = Steady::now() + to_duration(timeout_s);
  }
  return out;
}

void Hmr2300::power_cycled() {
  std::lock_guard lock(impl_->mutex);
  impl_->streaming = false;
  impl_->readings.clear();
  impl_->replies.clear();
  impl_->parser.set_mode(FrameParser::Mode::ascii);
  impl_->fresh = true;
  impl_->format = OutputFormat::ascii;  // factory setting
  ::tcflush(impl_->port.native_handle(), TCIFLUSH);
}

instruments::MagnetometerCounters Hmr2300::counters() const {
  std::lock_guard lock(impl_->mutex);
  const ParserStats& s = impl_->parser.stats();
  return {s.frames, s.bad_frames, s.resyncs};
}

}  // namespace hb::hmr2300
