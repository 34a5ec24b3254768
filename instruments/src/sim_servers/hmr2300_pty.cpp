#include "hb/sim/hmr2300_pty.hpp"

#include <fcntl.h>
#include <poll.h>
#include <pty.h>
#include <sys/eventfd.h>
#include <sys/stat.h>
#include <termios.h>
#include <unistd.h>

#include <algorithm>
#include <array>
#include <cctype>
#include <cerrno>
#include <cmath>
#include <cstring>
#include <mutex>
#include <stdexcept>
#include <string_view>
#include <thread>

#include "hb/hmr2300/frame_parser.hpp"
#include "hb/hmr2300/protocol.hpp"

namespace hb::sim {

// The simulator speaks the driver's protocol layer: framing, rates and scale from one place.
using namespace hb::hmr2300;

namespace {

constexpr const char* kSimName = "HMR2300 sim";
constexpr std::size_t kMaxCommandBytes = 32;    // longer lines are "over-long": Re-Enter
constexpr std::size_t kMaxOutputBytes = 65536;  // an unread pty: drop rather than grow
constexpr double kIdlePoll_s = 0.01;            // how often power and silence are looked at
constexpr double kMaxLag_s = 0.25;              // further behind than this: skip, don't burst

[[noreturn]] void sys_error(const std::string& op) {
  throw instruments::InstrumentError(kSimName, op, std::strerror(errno));
}

bool all_digits(std::string_view s) {
  if (s.empty()) return false;
  for (char c : s) {
    if (c < '0' || c > '9') return false;
  }
  return true;
}

std::string two_digits(int v) {
  return std::string{static_cast<char>('0' + v / 10 % 10), static_cast<char>('0' + v % 10)};
}

// As the sensor writes it: "BAUD= 9600", "BAUD= 19,200".
std::string baud_text(int baud) {
  std::string digits = std::to_string(baud);
  if (digits.size() > 4) digits.insert(digits.size() - 3, ",");
  return "BAUD= " + digits;
}

constexpr std::array kPtyFaults{sim::FaultKind::sensor_silent,     sim::FaultKind::sensor_stuck,
                                sim::FaultKind::sensor_garbage,    sim::FaultKind::sensor_truncated,
                                sim::FaultKind::sensor_flip_bytes, sim::FaultKind::sensor_unplug};

}  // namespace

struct Hmr2300Pty::State {
  State(sim::SensorModel& s, instruments::Clock& c) : sensor(s), clock(c) {}

  sim::SensorModel& sensor;
  instruments::Clock& clock;
  int master = -1;
  int slave = -1;  // held open so the master never sees EIO while no driver is connected
  int wake = -1;
  std::string slave_name;
  std::thread thread;
  std::atomic<bool> stopping{false};
  std::atomic<bool> silent{false};
  std::atomic<bool> flip{false};
  std::mutex inject_mutex;  // guards injected, schedule and dut_power
  std::string injected;
  std::shared_ptr<sim::FaultSchedule> schedule;
  std::function<void(bool)> dut_power;

  // Serving thread only.
  std::string out;
  std::string line;
  bool overlong = false;
  bool write_enabled = false;
  bool streaming = false;
  bool was_powered = true;
  std::uint64_t seen_power_ups = 0;  // catches an off-on cycle between two looks
  int stream_rate = 0;
  std::int64_t next_k = 0;          // the next streamed sample is at t = next_k / rate
  std::uint64_t truncate_left = 0;  // frames still to cut short (sensor_truncated)
  std::uint64_t flip_left = 0;      // frames still to get a flipped byte (sensor_flip_bytes)

  void signal() const {
    const std::uint64_t one = 1;
    [[maybe_unused]] const ssize_t n = ::write(wake, &one, sizeof one);
  }

  void send(std::string_view bytes) {
    if (out.size() + bytes.size() <= kMaxOutputBytes) out.append(bytes);
  }
  void reply(std::string_view text) {
    send(text);
    send(std::string_view(&kCr, 1));
  }

  void emit_reading(double t_s, bool binary) {
    sim::SensorReading r;
    try {
      r = sensor.sample(t_s);
    } catch (const std::logic_error&) {
      return;  // powered off since we looked: a dead sensor sends nothing
    }
    std::string frame = binary ? encode_binary_frame(r.counts) : encode_ascii_frame(r.counts);
    if (flip.exchange(false)) frame[0] = static_cast<char>(frame[0] ^ 0x80);
    if (flip_left > 0) {
      --flip_left;
      char& checked = binary ? frame.back() : frame.front();
      checked = static_cast<char>(checked ^ 0x80);
    }
    if (truncate_left > 0) {
      --truncate_left;
      // ASCII keeps its CR, so each cut frame is one bad line. Binary loses its CR too: two
      // cut frames that kept theirs would form a 7-byte window ending in CR (a false frame).
      frame.resize(frame.size() / 2);
      if (!binary) frame += kCr;
    }
    send(frame);
  }

  // The scheduled faults due now (see the header). Serving thread only.
  void apply_faults(double now_s) {
    std::shared_ptr<sim::FaultSchedule> s;
    std::function<void(bool)> relay;
    {
      std::lock_guard lock(inject_mutex);
      s = schedule;
      relay = dut_power;
    }
    if (!s) return;
    for (const sim::FaultEvent& e : s->take_due(kPtyFaults, now_s)) {
      if (sim::apply_sensor_fault(sensor, e)) continue;
      switch (e.fault.kind) {
        case sim::FaultKind::sensor_garbage:
          send(e.fault.bytes);
          break;
        case sim::FaultKind::sensor_truncated:
          truncate_left += e.fault.count;
          break;
        case sim::FaultKind::sensor_flip_bytes:
          flip_left += e.fault.count;
          break;
        case sim::FaultKind::sensor_unplug:
          if (relay) {
            relay(false);
          } else {
            sensor.set_power(false, now_s);
          }
          break;
        default:
          break;
      }
    }
  }

  void start_stream(double now_s, int rate) {
    streaming = true;
    stream_rate = rate;
    next_k = static_cast<std::int64_t>(std::ceil(now_s * rate));
  }

  void on_bytes(std::string_view bytes) {
    for (char c : bytes) {
      if (c == kEsc) {
        streaming = false;
        line.clear();
        overlong = false;
      } else if (c == kCr) {
        if (overlong) {
          write_enabled = false;
          reply("Re-Enter");
        } else {
          handle(line);
        }
        line.clear();
        overlong = false;
      } else if (c != '\n') {
        if (line.size() >= kMaxCommandBytes) {
          overlong = true;
        } else {
          line += static_cast<char>(std::toupper(static_cast<unsigned char>(c)));
        }
      }
    }
  }

  void handle(std::string_view cmd) {
    while (!cmd.empty() && cmd.front() == ' ') cmd.remove_prefix(1);
    while (!cmd.empty() && cmd.back() == ' ') cmd.remove_suffix(1);
    if (cmd.empty()) return;
    const bool armed = write_enabled;
    write_enabled = false;  // WE arms the next command only
    if (cmd.size() < 3 || cmd[0] != '*' || !all_digits(cmd.substr(1, 2))) {
      reply("Re-Enter");
      return;
    }
    sim::SensorSettings st = sensor.settings();
    const int id = (cmd[1] - '0') * 10 + (cmd[2] - '0');
    if (id != kBroadcastId && id != st.device_id) {
      write_enabled = armed;  // another device's command
      return;
    }
    const std::string_view body = cmd.substr(3);
    const double now = clock.now_s();

    // Commands that need no write enable.
    if (body == "WE") {
      write_enabled = true;
      reply("OK");
    } else if (body == "P") {
      emit_reading(now, st.binary);
    } else if (body == "C") {
      start_stream(now, st.rate_sps);
    } else if (body == "]S" || body == "]R") {
      sensor.set_reset_pulse();
      reply(body == "]S" ? "SET" : "RST");
    } else if (body == "#") {
      reply("SER# " + sensor.truth().serial);
    } else if (body == "F") {
      reply("S/W vers: " + sensor.truth().firmware);
    } else if (body == "ID=") {
      reply("ID= " + two_digits(st.device_id));
    } else if (body == "Q") {
      reply("ID= " + two_digits(st.device_id) + " " + baud_text(st.baud) +
            (st.binary ? " BINARY" : " ASCII") + " R= " + std::to_string(st.rate_sps) +
            (st.set_reset_auto ? " S/R_ON" : " S/R_OFF") + (st.zero_on ? " ZERO_ON" : " ZERO_OFF") +
            (st.average_on ? " AVG_ON" : " AVG_OFF"));
    } else if (body == "RST") {
      streaming = false;
      sensor.set_reset_pulse();
      reply("OK");
      reply(baud_text(st.baud));
    } else if (is_config(body)) {
      if (!armed) {
        reply("WE_OFF");
      } else {
        configure(body, st);
      }
    } else {
      reply("Re-Enter");
    }
  }

  static bool is_config(std::string_view body) {
    for (std::string_view c : {"A", "B", "TN", "TF", "ZN", "ZF", "VN", "VF", "D"}) {
      if (body == c) return true;
    }
    return body.starts_with("R=") || body.starts_with("ID=") || body.starts_with("!BR=");
  }

  void configure(std::string_view body, sim::SensorSettings st) {
    std::string answer = "OK";
    std::string second;
    if (body == "A" || body == "B") {
      st.binary = body == "B";
      answer = st.binary ? "BINARY_ON" : "ASCII_ON";
    } else if (body == "TN" || body == "TF") {
      st.set_reset_auto = body == "TN";
      answer = st.set_reset_auto ? "S/R_ON" : "S/R_OFF";
    } else if (body == "ZN" || body == "ZF") {
      st.zero_on = body == "ZN";
      answer = st.zero_on ? "ZERO_ON" : "ZERO_OFF";
    } else if (body == "VN" || body == "VF") {
      st.average_on = body == "VN";
      answer = st.average_on ? "AVG_ON" : "AVG_OFF";
    } else if (body == "D") {
      st = sim::SensorSettings{};
      second = baud_text(st.baud);
    } else if (body.starts_with("R=")) {
      const std::string_view v = body.substr(2);
      if (!all_digits(v) || v.size() > 3 || !is_supported_rate(std::stoi(std::string(v)))) {
        reply("Re-Enter");
        return;
      }
      st.rate_sps = std::stoi(std::string(v));
    } else if (body.starts_with("ID=")) {
      const std::string_view v = body.substr(3);
      if (!all_digits(v) || v.size() > 2 || std::stoi(std::string(v)) > 98) {
        reply("Re-Enter");
        return;
      }
      st.device_id = std::stoi(std::string(v));
    } else {  // !BR=
      const std::string_view v = body.substr(4);
      if (v != "S" && v != "F") {
        reply("Re-Enter");
        return;
      }
      const auto& bauds = instruments::kHmr2300.bauds;  // slowest first
      st.baud = v == "F" ? bauds.back() : bauds.front();
      second = baud_text(st.baud);
    }
    try {
      sensor.apply(st);
    } catch (const std::invalid_argument&) {
      reply("Re-Enter");
      return;
    }
    reply(answer);
    if (!second.empty()) reply(second);
  }

  void run() {
    char buf[256];
    while (!stopping.load()) {
      const double now = clock.now_s();
      apply_faults(now);
      const bool powered = sensor.powered();
      const std::uint64_t power_ups = sensor.power_ups();
      if (powered != was_powered || power_ups != seen_power_ups) {
        // Either edge: whatever was streaming or half-typed is gone; at power-up the model has
        // restored factory settings (polled, ASCII, 20 sps).
        streaming = false;
        write_enabled = false;
        line.clear();
        overlong = false;
        out.clear();
        was_powered = powered;
        seen_power_ups = power_ups;
      }
      {
        std::lock_guard lock(inject_mutex);
        send(injected);
        injected.clear();
      }
      const bool active = powered && !silent.load() && !sensor.silent();
      double timeout_s = kIdlePoll_s;
      if (active && streaming) {
        const sim::SensorSettings st = sensor.settings();
        if (st.rate_sps != stream_rate ||
            now - static_cast<double>(next_k) / stream_rate > kMaxLag_s) {
          start_stream(now, st.rate_sps);
        }
        while (static_cast<double>(next_k) / stream_rate <= now) {
          emit_reading(static_cast<double>(next_k) / stream_rate, st.binary);
          ++next_k;
        }
        timeout_s = std::min(timeout_s, static_cast<double>(next_k) / stream_rate - now);
      }
      if (!out.empty()) {
        const ssize_t w = ::write(master, out.data(), out.size());
        if (w > 0) out.erase(0, static_cast<std::size_t>(w));
      }
      pollfd fds[2] = {{master, static_cast<short>(POLLIN | (out.empty() ? 0 : POLLOUT)), 0},
                       {wake, POLLIN, 0}};
      timeout_s = std::max(timeout_s, 0.0);
      const timespec ts{static_cast<time_t>(timeout_s),
                        static_cast<long>((timeout_s - std::floor(timeout_s)) * 1e9)};
      if (::ppoll(fds, 2, &ts, nullptr) < 0) continue;  // EINTR
      if (fds[1].revents & POLLIN) {
        std::uint64_t v = 0;
        [[maybe_unused]] const ssize_t n = ::read(wake, &v, sizeof v);
      }
      if (fds[0].revents & POLLIN) {
        const ssize_t n = ::read(master, buf, sizeof buf);
        // A powered-off or silent sensor hears nothing.
        if (n > 0 && sensor.powered() && !silent.load() && !sensor.silent()) {
          on_bytes(std::string_view(buf, static_cast<std::size_t>(n)));
        }
      }
    }
  }
};

Hmr2300Pty::Hmr2300Pty(sim::SensorModel& sensor, instruments::Clock& clock, std::string link_path)
    : state_(std::make_unique<State>(sensor, clock)), link_path_(std::move(link_path)) {}

Hmr2300Pty::~Hmr2300Pty() { stop(); }

void Hmr2300Pty::start() {
  State& s = *state_;
  if (s.thread.joinable()) return;
  if (::openpty(&s.master, &s.slave, nullptr, nullptr, nullptr) != 0) sys_error("openpty");
  // Raw before anything is written, or the line discipline turns CR into LF and echoes
  // (docs/protocols/hmr2300.md, "Testing on a pseudo-terminal").
  termios tio{};
  if (::tcgetattr(s.slave, &tio) != 0) sys_error("tcgetattr");
  ::cfmakeraw(&tio);
  if (::tcsetattr(s.slave, TCSANOW, &tio) != 0) sys_error("tcsetattr");
  ::fcntl(s.master, F_SETFL, ::fcntl(s.master, F_GETFL) | O_NONBLOCK);
  ::fcntl(s.master, F_SETFD, FD_CLOEXEC);
  ::fcntl(s.slave, F_SETFD, FD_CLOEXEC);
  char name[128];
  if (::ttyname_r(s.slave, name, sizeof name) != 0) sys_error("ttyname");
  s.slave_name = name;
  s.wake = ::eventfd(0, EFD_NONBLOCK | EFD_CLOEXEC);
  if (s.wake < 0) sys_error("eventfd");

  struct stat st {};
  if (::lstat(link_path_.c_str(), &st) == 0 && !S_ISLNK(st.st_mode)) {
    stop();
    throw instruments::InstrumentError(kSimName, "link " + link_path_,
                                       "exists and is not a symlink; not replacing it");
  }
  // Atomic replacement: a driver never sees the link missing or half made.
  const std::string tmp = link_path_ + ".tmp" + std::to_string(::getpid());
  ::unlink(tmp.c_str());
  if (::symlink(name, tmp.c_str()) != 0 || ::rename(tmp.c_str(), link_path_.c_str()) != 0) {
    const int err = errno;
    ::unlink(tmp.c_str());
    stop();
    errno = err;
    sys_error("link " + link_path_);
  }
  s.was_powered = s.sensor.powered();
  s.seen_power_ups = s.sensor.power_ups();
  s.stopping = false;
  s.thread = std::thread([&s] { s.run(); });
}

void Hmr2300Pty::stop() {
  State& s = *state_;
  if (s.thread.joinable()) {
    s.stopping = true;
    s.signal();
    s.thread.join();
    char target[256];
    const ssize_t n = ::readlink(link_path_.c_str(), target, sizeof target - 1);
    if (n > 0 && std::string_view(target, static_cast<std::size_t>(n)) == s.slave_name) {
      ::unlink(link_path_.c_str());
    }
  }
  for (int* fd : {&s.master, &s.slave, &s.wake}) {
    if (*fd >= 0) ::close(*fd);
    *fd = -1;
  }
  s.slave_name.clear();
}

std::string Hmr2300Pty::slave_path() const { return state_->slave_name; }

void Hmr2300Pty::inject_garbage(std::string bytes) {
  {
    std::lock_guard lock(state_->inject_mutex);
    state_->injected += bytes;
  }
  if (state_->wake >= 0) state_->signal();
}

void Hmr2300Pty::set_silent(bool silent) { state_->silent = silent; }

void Hmr2300Pty::flip_next_byte() { state_->flip = true; }

void Hmr2300Pty::set_fault_schedule(std::shared_ptr<sim::FaultSchedule> schedule,
                                    std::function<void(bool on)> dut_power) {
  {
    std::lock_guard lock(state_->inject_mutex);
    state_->schedule = std::move(schedule);
    state_->dut_power = std::move(dut_power);
  }
  if (state_->wake >= 0) state_->signal();
}

}  // namespace hb::sim
