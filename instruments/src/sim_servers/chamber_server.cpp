#include "hb/sim/chamber_server.hpp"

#include <fcntl.h>
#include <modbus/modbus.h>
#include <netdb.h>
#include <netinet/in.h>
#include <sys/select.h>
#include <sys/socket.h>
#include <unistd.h>

#include <algorithm>
#include <array>
#include <atomic>
#include <cerrno>
#include <mutex>
#include <span>
#include <system_error>
#include <thread>
#include <vector>

#include "hb/modbus/chamber_map.hpp"
#include "hb/modbus/packing.hpp"
#include "hb/modbus/register_map.hpp"
#include "tcp_listen.hpp"

namespace hb::sim {

namespace {

namespace cm = modbus::chamber;
using modbus::kExceptionDeviceFailure;
using modbus::kExceptionIllegalAddress;
using modbus::kExceptionIllegalFunction;
using modbus::kExceptionIllegalValue;

constexpr int kUnitNone = 255;               // Modbus TCP: "unit id not used"
constexpr int kExceptionGatewayTarget = 11;  // 0x0B: no such unit behind this server
constexpr std::uint16_t kProtocolVersion = cm::kProtocolMajor << 8;

struct Exception {
  int code;
};

void put_float(std::uint16_t* regs, int at, double v) {
  const auto w = modbus::pack_float32(static_cast<float>(v));
  regs[at] = w[0];
  regs[at + 1] = w[1];
}

double float_at(const std::uint16_t* regs, int at) {
  return modbus::unpack_float32(regs[at], regs[at + 1]);
}

}  // namespace

struct ChamberServer::Impl {
  ChamberModel& chamber;
  std::string host;
  std::uint16_t port;
  int unit;
  modbus_t* ctx = nullptr;
  modbus_mapping_t* map = nullptr;
  int header = 0;
  int listen_fd = -1;
  int wake_r = -1, wake_w = -1;
  std::vector<int> client_fds;
  std::thread thread;
  std::mutex mutex;
  bool stop_requested = false;
  std::uint64_t drops_sent = 0, drops_done = 0;
  std::atomic<std::uint64_t> requests{0};

  Impl(ChamberModel& c, std::string h, std::uint16_t p, int u)
      : chamber(c), host(std::move(h)), port(p), unit(u) {
    ctx = modbus_new_tcp(nullptr, 0);
    map = modbus_mapping_new_start_address(0, 0, 0, 0, 0, cm::kHoldingEnd, 0, cm::kInputEnd);
    if (ctx == nullptr || map == nullptr)
      throw std::system_error(errno, std::generic_category(), "ChamberServer: libmodbus");
    modbus_set_error_recovery(ctx, MODBUS_ERROR_RECOVERY_NONE);
    header = modbus_get_header_length(ctx);
  }
  ~Impl() {
    modbus_mapping_free(map);
    modbus_free(ctx);
  }

  void bind_listener() {
    const TcpListener l = tcp_listen(host, port, "ChamberServer");
    listen_fd = l.fd;
    port = l.port;
  }

  void close_clients() {
    for (const int fd : client_fds) ::close(fd);
    client_fds.clear();
  }

  void wake() {
    const char byte = 1;
    [[maybe_unused]] const auto n = ::write(wake_w, &byte, 1);
  }

  // The device's registers now, into the mapping libmodbus answers reads from.
  void refresh() {
    std::uint16_t* hr = map->tab_registers;
    put_float(hr, addr(cm::Holding::setpoint_C), chamber.setpoint_C());
    put_float(hr, addr(cm::Holding::ramp_rate_C_per_min), chamber.ramp_rate_C_per_min());
    const instruments::ChamberStatus s = chamber.status();
    hr[addr(cm::Holding::control)] = s.running ? cm::kControlRun : 0;
    put_float(hr, addr(cm::Holding::deviation_band_C), chamber.deviation_band_C());
    put_float(hr, addr(cm::Holding::setpoint_low_C), chamber.params().min_C);
    put_float(hr, addr(cm::Holding::setpoint_high_C), chamber.params().max_C);
    std::uint16_t* ir = map->tab_input_registers;
    const instruments::ChamberReading r = chamber.reading();
    put_float(ir, addr(cm::Input::air_C), r.air_C);
    put_float(ir, addr(cm::Input::working_setpoint_C), r.working_setpoint_C);
    put_float(ir, addr(cm::Input::dut_C), r.dut_C);
    ir[addr(cm::Input::status)] = static_cast<std::uint16_t>(
        (s.running ? cm::kStatusRunning : 0) | (s.ramping ? cm::kStatusRamping : 0) |
        (s.at_setpoint ? cm::kStatusAtSetpoint : 0) | (s.any_alarm ? cm::kStatusAnyAlarm : 0));
    ir[addr(cm::Input::alarms)] = s.alarms;
    ir[addr(cm::Input::server_heartbeat)] = s.server_heartbeat;
    ir[addr(cm::Input::protocol_version)] = kProtocolVersion;
    const auto model = modbus::pack_string16(chamber.params().model.substr(0, 16), 8);
    const auto serial = modbus::pack_string16(chamber.params().serial.substr(0, 16), 8);
    std::copy(model.begin(), model.end(), ir + addr(cm::Input::model));
    std::copy(serial.begin(), serial.end(), ir + addr(cm::Input::serial));
  }

  int u16(const std::uint8_t* req, int at) const {
    return (req[header + at] << 8) | req[header + at + 1];
  }

  // A write of `values` at HR `a`: overlaid on the current registers, then every value it
  // touches applied, in address order.
  void write_holding(int a, std::span<const std::uint16_t> values) {
    const int n = static_cast<int>(values.size());
    if (a < 0 || a + n > cm::kHoldingEnd) throw Exception{kExceptionIllegalAddress};
    const auto touches = [&](cm::Holding r, int width) {
      return a < addr(r) + width && addr(r) < a + n;
    };
    if (touches(cm::Holding::setpoint_low_C, 4)) throw Exception{kExceptionIllegalAddress};
    std::array<std::uint16_t, cm::kHoldingEnd> hr{};
    std::copy(map->tab_registers, map->tab_registers + cm::kHoldingEnd, hr.begin());
    std::copy(values.begin(), values.end(), hr.begin() + a);
    try {
      if (touches(cm::Holding::setpoint_C, 2))
        chamber.set_setpoint_C(float_at(hr.data(), addr(cm::Holding::setpoint_C)));
      if (touches(cm::Holding::ramp_rate_C_per_min, 2))
        chamber.set_ramp_rate_C_per_min(
            float_at(hr.data(), addr(cm::Holding::ramp_rate_C_per_min)));
      if (touches(cm::Holding::control, 1)) {
        const std::uint16_t control = hr[addr(cm::Holding::control)];
        if (control & cm::kControlAlarmReset) chamber.reset_alarms();
        chamber.set_running((control & cm::kControlRun) != 0);
      }
      if (touches(cm::Holding::deviation_band_C, 2))
        chamber.set_deviation_band_C(float_at(hr.data(), addr(cm::Holding::deviation_band_C)));
    } catch (const DeviceRefusal& e) {
      throw Exception{e.kind() == DeviceRefusal::Kind::illegal_value ? kExceptionIllegalValue
                                                                     : kExceptionDeviceFailure};
    }
  }

  void dispatch(const std::uint8_t* req) {
    const int function = req[header];
    const int a = u16(req, 1);
    switch (function) {
      case MODBUS_FC_READ_HOLDING_REGISTERS:
      case MODBUS_FC_READ_INPUT_REGISTERS: {
        const int n = u16(req, 3);
        if (n < 1 || n > MODBUS_MAX_READ_REGISTERS) throw Exception{kExceptionIllegalValue};
        const int end =
            function == MODBUS_FC_READ_HOLDING_REGISTERS ? cm::kHoldingEnd : cm::kInputEnd;
        if (a + n > end) throw Exception{kExceptionIllegalAddress};
        return;
      }
      case MODBUS_FC_WRITE_SINGLE_REGISTER: {
        const auto v = static_cast<std::uint16_t>(u16(req, 3));
        write_holding(a, std::span<const std::uint16_t>(&v, 1));
        return;
      }
      case MODBUS_FC_WRITE_MULTIPLE_REGISTERS: {
        const int n = u16(req, 3);
        if (n < 1 || n > MODBUS_MAX_WRITE_REGISTERS || req[header + 5] != 2 * n)
          throw Exception{kExceptionIllegalValue};
        std::vector<std::uint16_t> values(static_cast<std::size_t>(n));
        for (int i = 0; i < n; ++i)
          values[static_cast<std::size_t>(i)] = static_cast<std::uint16_t>(u16(req, 6 + 2 * i));
        write_holding(a, values);
        return;
      }
      default:
        throw Exception{kExceptionIllegalFunction};
    }
  }

  void serve(int fd) {
    std::uint8_t req[MODBUS_TCP_MAX_ADU_LENGTH];
    modbus_set_socket(ctx, fd);
    const int len = modbus_receive(ctx, req);
    if (len < 0) {
      ::close(fd);
      client_fds.erase(std::remove(client_fds.begin(), client_fds.end(), fd), client_fds.end());
      return;
    }
    if (len == 0) return;
    ++requests;
    int rc = 0;
    const int unit_id = req[header - 1];
    if (unit_id != unit && unit_id != kUnitNone) {
      rc = modbus_reply_exception(ctx, req, kExceptionGatewayTarget);
    } else {
      try {
        refresh();
        dispatch(req);
        refresh();  // a write's effect, so its echo and a read after it agree
        rc = modbus_reply(ctx, req, len, map);
      } catch (const Exception& e) {
        rc = modbus_reply_exception(ctx, req, static_cast<unsigned>(e.code));
      }
    }
    if (rc < 0) {
      ::close(fd);
      client_fds.erase(std::remove(client_fds.begin(), client_fds.end(), fd), client_fds.end());
    }
  }

  bool apply_commands() {
    std::lock_guard lock(mutex);
    if (stop_requested) return false;
    if (drops_done < drops_sent) {
      close_clients();
      drops_done = drops_sent;
    }
    return true;
  }

  void loop() {
    while (apply_commands()) {
      fd_set readable;
      FD_ZERO(&readable);
      FD_SET(wake_r, &readable);
      FD_SET(listen_fd, &readable);
      int max_fd = std::max(wake_r, listen_fd);
      for (const int fd : client_fds) {
        FD_SET(fd, &readable);
        max_fd = std::max(max_fd, fd);
      }
      if (select(max_fd + 1, &readable, nullptr, nullptr, nullptr) < 0) {
        if (errno == EINTR) continue;
        break;
      }
      if (FD_ISSET(wake_r, &readable)) {
        char buf[64];
        [[maybe_unused]] const auto r = ::read(wake_r, buf, sizeof buf);
      }
      if (FD_ISSET(listen_fd, &readable)) {
        const int fd = accept4(listen_fd, nullptr, nullptr, SOCK_CLOEXEC);
        if (fd >= 0) client_fds.push_back(fd);
      }
      const std::vector<int> ready = client_fds;
      for (const int fd : ready)
        if (FD_ISSET(fd, &readable)) serve(fd);
    }
    close_clients();
    ::close(listen_fd);
    listen_fd = -1;
  }
};

ChamberServer::ChamberServer(ChamberModel& chamber, std::string host, std::uint16_t port, int unit)
    : impl_(std::make_unique<Impl>(chamber, std::move(host), port, unit)) {}

ChamberServer::~ChamberServer() { stop(); }

void ChamberServer::start() {
  if (impl_->thread.joinable()) return;
  impl_->stop_requested = false;
  impl_->bind_listener();
  int fds[2];
  if (pipe2(fds, O_CLOEXEC | O_NONBLOCK) != 0) {
    const int err = errno;
    ::close(impl_->listen_fd);
    impl_->listen_fd = -1;
    throw std::system_error(err, std::generic_category(), "ChamberServer: pipe");
  }
  impl_->wake_r = fds[0];
  impl_->wake_w = fds[1];
  impl_->thread = std::thread([this] { impl_->loop(); });
}

void ChamberServer::stop() {
  if (!impl_->thread.joinable()) return;
  {
    std::lock_guard lock(impl_->mutex);
    impl_->stop_requested = true;
  }
  impl_->wake();
  impl_->thread.join();
  ::close(impl_->wake_r);
  ::close(impl_->wake_w);
  impl_->wake_r = impl_->wake_w = -1;
}

std::uint16_t ChamberServer::port() const { return impl_->port; }

std::string ChamberServer::uri() const {
  return "modbus-tcp://" + impl_->host + ":" + std::to_string(impl_->port) +
         "?unit=" + std::to_string(impl_->unit);
}

void ChamberServer::drop_connections() {
  {
    std::lock_guard lock(impl_->mutex);
    ++impl_->drops_sent;
  }
  impl_->wake();
  // Returns once the loop has closed them; it notices at its next turn.
  for (;;) {
    {
      std::lock_guard lock(impl_->mutex);
      if (impl_->drops_done >= impl_->drops_sent) return;
    }
    std::this_thread::yield();
  }
}

std::uint64_t ChamberServer::requests() const { return impl_->requests; }

}  // namespace hb::sim
