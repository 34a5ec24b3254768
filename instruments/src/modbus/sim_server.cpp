#include "hb/modbus/sim_server.hpp"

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
#include <condition_variable>
#include <functional>
#include <mutex>
#include <optional>
#include <system_error>
#include <thread>
#include <vector>

#include "hb/modbus/packing.hpp"
#include "hb/modbus/register_map.hpp"
#include "hb/sim/sensor_model.hpp"

namespace hb::modbus {

namespace {

using Vec3 = instruments::Vec3;

constexpr int kUnitNone = 255;               // Modbus TCP: "unit id not used"
constexpr int kExceptionGatewayTarget = 11;  // 0x0B: no such unit behind this server

// Thrown while handling a request; becomes an exception reply.
struct Exception {
  int code;
};

bool holding_readable(int r) {
  return r >= 0 && r < kHoldingEnd && r != 15 && !(r >= 22 && r <= 31);
}
bool holding_writable(int r) {
  return holding_readable(r) && r != addr(Holding::field_limit_nT) &&
         r != addr(Holding::field_limit_nT) + 1;
}

// The Modbus data model limits: quantity outside them is exception 03 (Modbus application
// protocol v1.1b3, §6), checked before the address.
void check_quantity(int n, int max) {
  if (n < 1 || n > max) throw Exception{kExceptionIllegalValue};
}

void check_range(int a, int n, int end) {
  if (a < 0 || a + n > end) throw Exception{kExceptionIllegalAddress};
}

// The edge faults this server applies (the per-request ones come from on_request()).
constexpr std::array kServerFaults{
    sim::FaultKind::refuse_connections, sim::FaultKind::latch_fault, sim::FaultKind::interlock_open,
    sim::FaultKind::stop_server_heartbeat, sim::FaultKind::sensor_unplug};

timeval to_timeval(double s) {
  s = std::clamp(s, 0.0, 3600.0);
  const auto whole = static_cast<long>(s);
  return {whole, static_cast<long>((s - static_cast<double>(whole)) * 1e6)};
}

}  // namespace

struct ModbusSimServer::Impl {
  sim::CoilSystem& coils;
  std::string host;
  std::uint16_t port;
  int unit;

  modbus_t* ctx = nullptr;  // framing only: each client's socket is set before use
  modbus_mapping_t* map = nullptr;
  int header = 0;

  int listen_fd = -1;
  int wake_r = -1, wake_w = -1;
  std::vector<int> client_fds;
  std::thread thread;

  std::mutex mutex;  // guards the fields below
  std::condition_variable cv;
  bool stop_requested = false;
  bool refuse = false;
  std::uint64_t commands_sent = 0, commands_done = 0;
  std::uint64_t drops_sent = 0, drops_done = 0;
  std::chrono::milliseconds delay{0};
  std::shared_ptr<sim::FaultSchedule> schedule;
  const instruments::Clock* fault_clock = nullptr;

  bool fault_refuse = false;  // loop thread only: a refuse_connections fault is on

  std::atomic<bool> running{false};
  std::atomic<std::uint64_t> requests{0};
  std::atomic<std::size_t> clients{0};

  Impl(sim::CoilSystem& c, std::string h, std::uint16_t p, int u)
      : coils(c), host(std::move(h)), port(p), unit(u) {
    ctx = modbus_new_tcp(nullptr, 0);
    map = modbus_mapping_new_start_address(0, kCoilEnd, 0, kDiscreteInputEnd, 0, kHoldingEnd, 0,
                                           kInputEnd);
    if (ctx == nullptr || map == nullptr) {
      throw std::system_error(errno, std::generic_category(), "ModbusSimServer: libmodbus");
    }
    modbus_set_error_recovery(ctx, MODBUS_ERROR_RECOVERY_NONE);
    header = modbus_get_header_length(ctx);
  }

  ~Impl() {
    modbus_mapping_free(map);
    modbus_free(ctx);
  }

  // --- sockets ---

  void bind_listener() {
    addrinfo hints{};
    hints.ai_family = AF_UNSPEC;
    hints.ai_socktype = SOCK_STREAM;
    hints.ai_flags = AI_PASSIVE | AI_NUMERICSERV;
    addrinfo* found = nullptr;
    const int gai = getaddrinfo(host.c_str(), std::to_string(port).c_str(), &hints, &found);
    if (gai != 0) {
      throw std::system_error(EINVAL, std::generic_category(),
                              "ModbusSimServer: " + host + ": " + gai_strerror(gai));
    }
    int err = 0;
    for (addrinfo* ai = found; ai != nullptr; ai = ai->ai_next) {
      // CLOEXEC: a child process (mbpoll in the tests) must not keep the port open.
      const int fd = socket(ai->ai_family, ai->ai_socktype | SOCK_CLOEXEC, ai->ai_protocol);
      if (fd < 0) {
        err = errno;
        continue;
      }
      const int one = 1;
      setsockopt(fd, SOL_SOCKET, SO_REUSEADDR, &one, sizeof one);
      if (bind(fd, ai->ai_addr, ai->ai_addrlen) == 0 && listen(fd, 16) == 0) {
        sockaddr_storage bound{};
        socklen_t len = sizeof bound;
        getsockname(fd, reinterpret_cast<sockaddr*>(&bound), &len);
        port =
            ntohs(bound.ss_family == AF_INET6 ? reinterpret_cast<sockaddr_in6*>(&bound)->sin6_port
                                              : reinterpret_cast<sockaddr_in*>(&bound)->sin_port);
        listen_fd = fd;
        freeaddrinfo(found);
        return;
      }
      err = errno;
      ::close(fd);
    }
    freeaddrinfo(found);
    throw std::system_error(err, std::generic_category(),
                            "ModbusSimServer: bind " + host + ":" + std::to_string(port));
  }

  void close_listener() {
    if (listen_fd >= 0) ::close(listen_fd);
    listen_fd = -1;
  }

  void close_client(int fd) {
    ::close(fd);
    client_fds.erase(std::remove(client_fds.begin(), client_fds.end(), fd), client_fds.end());
    clients = client_fds.size();
  }

  void close_clients() {
    for (const int fd : client_fds) ::close(fd);
    client_fds.clear();
    clients = 0;
  }

  void wake() {
    const char byte = 1;
    [[maybe_unused]] const auto n = ::write(wake_w, &byte, 1);
  }

  // Sends a command to the loop and waits until it has been carried out.
  void command(const std::function<void()>& set) {
    std::unique_lock lock(mutex);
    set();
    const std::uint64_t mine = ++commands_sent;
    if (!running) {
      commands_done = mine;
      return;
    }
    lock.unlock();
    wake();
    lock.lock();
    cv.wait(lock, [&] { return commands_done >= mine || !running; });
  }

  // --- the loop ---

  // Returns false when asked to stop.
  bool apply_commands() {
    std::lock_guard lock(mutex);
    if (stop_requested) return false;
    if (drops_done < drops_sent) {
      close_clients();
      drops_done = drops_sent;
    }
    update_listener_locked();
    commands_done = commands_sent;
    cv.notify_all();
    return true;
  }

  void update_listener_locked() {
    if (refuse || fault_refuse) {
      close_listener();
    } else if (listen_fd < 0) {
      try {
        bind_listener();
      } catch (const std::system_error&) {
        // The port may be briefly taken; the loop retries at its next turn (select timeout).
      }
    }
  }

  std::pair<std::shared_ptr<sim::FaultSchedule>, const instruments::Clock*> faults() {
    std::lock_guard lock(mutex);
    return {schedule, fault_clock};
  }

  // Applies the edge faults due now; returns true when a refusal started (every client,
  // the one being served included, is gone).
  bool apply_edges(sim::FaultSchedule& s, double now_s) {
    bool refused = false;
    for (const sim::FaultEvent& e : s.take_due(kServerFaults, now_s)) {
      if (e.fault.kind != sim::FaultKind::refuse_connections) {
        sim::apply_coil_fault(coils, e);
        continue;
      }
      fault_refuse = e.starts;
      if (e.starts) {
        close_clients();
        refused = true;
      }
      std::lock_guard lock(mutex);
      update_listener_locked();
    }
    return refused;
  }

  // Seconds until the next timed edge, if a schedule has one.
  std::optional<double> next_edge_in_s() {
    const auto [s, clock] = faults();
    if (!s) return std::nullopt;
    const auto next = s->next_due_s(kServerFaults);
    if (!next) return std::nullopt;
    return *next - clock->now_s();
  }

  void loop() {
    while (apply_commands()) {
      if (const auto [s, clock] = faults(); s) apply_edges(*s, clock->now_s());
      fd_set readable;
      FD_ZERO(&readable);
      FD_SET(wake_r, &readable);
      int max_fd = wake_r;
      if (listen_fd >= 0) {
        FD_SET(listen_fd, &readable);
        max_fd = std::max(max_fd, listen_fd);
      }
      for (const int fd : client_fds) {
        FD_SET(fd, &readable);
        max_fd = std::max(max_fd, fd);
      }
      // Bounded only for a pending re-bind (retried every 100 ms) or a timed fault edge.
      std::optional<double> wait_s;
      if (listen_fd < 0 && !refuse && !fault_refuse) wait_s = 0.1;
      if (const auto edge_s = next_edge_in_s())
        wait_s = std::min(wait_s.value_or(*edge_s), *edge_s);
      timeval limit = to_timeval(wait_s.value_or(0.0));
      const int n = select(max_fd + 1, &readable, nullptr, nullptr, wait_s ? &limit : nullptr);
      if (n < 0) {
        if (errno == EINTR) continue;
        break;
      }
      if (FD_ISSET(wake_r, &readable)) {
        char buf[64];
        [[maybe_unused]] const auto r = ::read(wake_r, buf, sizeof buf);
      }
      if (listen_fd >= 0 && FD_ISSET(listen_fd, &readable)) {
        const int fd = accept4(listen_fd, nullptr, nullptr, SOCK_CLOEXEC);
        if (fd >= 0) {
          client_fds.push_back(fd);
          clients = client_fds.size();
        }
      }
      const std::vector<int> ready = client_fds;
      for (const int fd : ready) {
        // A fault while serving an earlier client may have closed this one.
        const bool open = std::find(client_fds.begin(), client_fds.end(), fd) != client_fds.end();
        if (open && FD_ISSET(fd, &readable)) serve(fd);
      }
    }
    close_clients();
    close_listener();
  }

  void serve(int fd) {
    std::uint8_t req[MODBUS_TCP_MAX_ADU_LENGTH];
    modbus_set_socket(ctx, fd);
    const int len = modbus_receive(ctx, req);
    if (len < 0) {  // closed by the client, or a broken frame: the link is unusable
      close_client(fd);
      return;
    }
    if (len == 0) return;
    ++requests;
    bool drop = false;
    int exception_code = 0;
    std::chrono::milliseconds late{0};
    if (const auto [s, clock] = faults(); s) {
      const double now = clock->now_s();
      const std::vector<sim::FaultSpec> due = s->on_request(now);
      if (apply_edges(*s, now)) return;
      for (const sim::FaultSpec& f : due) {
        drop = drop || f.kind == sim::FaultKind::drop_connection;
        if (f.kind == sim::FaultKind::modbus_exception) exception_code = f.code;
        if (f.kind == sim::FaultKind::late_reply) late += std::chrono::milliseconds(f.delay_ms);
      }
    }
    if (drop) {
      close_client(fd);
      return;
    }
    {
      std::unique_lock lock(mutex);
      const auto wait = delay + late;
      if (wait.count() > 0 && cv.wait_for(lock, wait, [&] { return stop_requested; })) return;
    }
    const int rc = exception_code != 0
                       ? modbus_reply_exception(ctx, req, static_cast<unsigned>(exception_code))
                       : handle(req, len);
    if (rc < 0) close_client(fd);
  }

  int handle(const std::uint8_t* req, int len) {
    const int unit_id = req[header - 1];
    if (unit_id != unit && unit_id != kUnitNone) {
      return modbus_reply_exception(ctx, req, kExceptionGatewayTarget);
    }
    try {
      dispatch(req);
    } catch (const Exception& e) {
      return modbus_reply_exception(ctx, req, static_cast<unsigned>(e.code));
    } catch (const sim::DeviceRefusal& e) {
      return modbus_reply_exception(ctx, req,
                                    e.kind() == sim::DeviceRefusal::Kind::illegal_value
                                        ? kExceptionIllegalValue
                                        : kExceptionDeviceFailure);
    }
    return modbus_reply(ctx, req, len, map);
  }

  int u16(const std::uint8_t* req, int at) const {
    return (req[header + at] << 8) | req[header + at + 1];
  }

  // Validates the request and carries out its effect on the device; for reads, fills `map`.
  void dispatch(const std::uint8_t* req) {
    const int function = req[header];
    const int a = u16(req, 1);
    switch (function) {
      case MODBUS_FC_READ_COILS: {
        const int n = u16(req, 3);
        check_quantity(n, MODBUS_MAX_READ_BITS);
        check_range(a, n, kCoilEnd);
        map->tab_bits[addr(Coil::dut_power)] = coils.dut_power() ? 1 : 0;
        return;
      }
      case MODBUS_FC_READ_DISCRETE_INPUTS: {
        const int n = u16(req, 3);
        check_quantity(n, MODBUS_MAX_READ_BITS);
        check_range(a, n, kDiscreteInputEnd);
        map->tab_input_bits[addr(DiscreteInput::interlock_closed)] = coils.interlock_closed();
        map->tab_input_bits[addr(DiscreteInput::estop_released)] = coils.estop_released();
        return;
      }
      case MODBUS_FC_READ_HOLDING_REGISTERS: {
        const int n = u16(req, 3);
        check_quantity(n, MODBUS_MAX_READ_REGISTERS);
        for (int r = a; r < a + n; ++r) {
          if (!holding_readable(r)) throw Exception{kExceptionIllegalAddress};
        }
        fill_holding(a, n);
        return;
      }
      case MODBUS_FC_READ_INPUT_REGISTERS: {
        const int n = u16(req, 3);
        check_quantity(n, MODBUS_MAX_READ_REGISTERS);
        check_range(a, n, kInputEnd);
        fill_input(a, n);
        return;
      }
      case MODBUS_FC_WRITE_SINGLE_COIL: {
        const int v = u16(req, 3);
        if (v != 0xFF00 && v != 0x0000) throw Exception{kExceptionIllegalValue};
        check_range(a, 1, kCoilEnd);
        coils.set_dut_power(v == 0xFF00);
        return;
      }
      case MODBUS_FC_WRITE_MULTIPLE_COILS: {
        const int n = u16(req, 3);
        check_quantity(n, MODBUS_MAX_WRITE_BITS);
        if (req[header + 5] != (n + 7) / 8) throw Exception{kExceptionIllegalValue};
        check_range(a, n, kCoilEnd);
        coils.set_dut_power((req[header + 6] & 1u) != 0);
        return;
      }
      case MODBUS_FC_WRITE_SINGLE_REGISTER: {
        const std::uint16_t v = static_cast<std::uint16_t>(u16(req, 3));
        write_holding(a, std::span<const std::uint16_t>(&v, 1));
        return;
      }
      case MODBUS_FC_WRITE_MULTIPLE_REGISTERS: {
        const int n = u16(req, 3);
        check_quantity(n, MODBUS_MAX_WRITE_REGISTERS);
        if (req[header + 5] != 2 * n) throw Exception{kExceptionIllegalValue};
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

  // --- holding registers ---

  static void put(std::uint16_t* table, int at, std::span<const std::uint16_t> words) {
    std::copy(words.begin(), words.end(), table + at);
  }
  void put_holding(int at, std::span<const std::uint16_t> words) {
    put(map->tab_registers, at, words);
  }
  void put_input(int at, std::span<const std::uint16_t> words) {
    put(map->tab_input_registers, at, words);
  }

  void fill_holding(int a, int n) {
    const auto wants = [&](Holding r, int size) { return a < addr(r) + size && addr(r) < a + n; };
    if (wants(Holding::setpoint_nT, 6)) put_holding(0, pack_vec3_float32(coils.setpoint_nT()));
    if (wants(Holding::control, 1)) map->tab_registers[addr(Holding::control)] = coils.control();
    if (wants(Holding::watchdog_ms, 1))
      map->tab_registers[addr(Holding::watchdog_ms)] = coils.watchdog_ms();
    if (wants(Holding::heartbeat, 1))
      map->tab_registers[addr(Holding::heartbeat)] = coils.heartbeat();
    if (wants(Holding::slew_nT_per_s, 2)) {
      put_holding(addr(Holding::slew_nT_per_s),
                  pack_float32(static_cast<float>(coils.slew_nT_per_s())));
    }
    if (wants(Holding::settle_tolerance_nT, 2)) {
      put_holding(addr(Holding::settle_tolerance_nT),
                  pack_float32(static_cast<float>(coils.settle_tolerance_nT())));
    }
    if (wants(Holding::field_limit_nT, 2)) {
      put_holding(addr(Holding::field_limit_nT),
                  pack_float32(static_cast<float>(coils.field_limit_nT())));
    }
    if (wants(Holding::current_setpoint_A, 6)) {
      put_holding(addr(Holding::current_setpoint_A), pack_vec3_float32(coils.current_setpoint_A()));
    }
    if (wants(Holding::coil_constant_nT_per_A, 6)) {
      put_holding(addr(Holding::coil_constant_nT_per_A),
                  pack_vec3_float32(coils.coil_constant_nT_per_A()));
    }
    if (wants(Holding::current_limit_A, 6)) {
      put_holding(addr(Holding::current_limit_A), pack_vec3_float32(coils.current_limit_A()));
    }
  }

  void write_holding(int a, std::span<const std::uint16_t> values) {
    const int n = static_cast<int>(values.size());
    for (int r = a; r < a + n; ++r) {
      if (!holding_writable(r)) throw Exception{kExceptionIllegalAddress};
    }
    const auto touched = [&](int r) { return r >= a && r < a + n; };
    const auto word = [&](int r) { return values[static_cast<std::size_t>(r - a)]; };
    // The float at `at` with the written words overlaid on its current ones; nullopt if the
    // request does not touch it.
    const auto overlay = [&](int at, double current) -> std::optional<double> {
      if (!touched(at) && !touched(at + 1)) return std::nullopt;
      Words2 w = pack_float32(static_cast<float>(current));
      if (touched(at)) w[0] = word(at);
      if (touched(at + 1)) w[1] = word(at + 1);
      return unpack_float32(w[0], w[1]);
    };
    const auto overlay3 = [&](Holding block, Vec3 current) -> std::optional<Vec3> {
      bool any = false;
      for (int axis = 0; axis < 3; ++axis) {
        if (const auto v =
                overlay(addr(block) + 2 * axis, current[static_cast<std::size_t>(axis)])) {
          current[static_cast<std::size_t>(axis)] = *v;
          any = true;
        }
      }
      return any ? std::optional<Vec3>(current) : std::nullopt;
    };

    if (const auto v = overlay3(Holding::setpoint_nT, coils.setpoint_nT()))
      coils.set_setpoint_nT(*v);
    if (touched(addr(Holding::control))) coils.write_control(word(addr(Holding::control)));
    if (touched(addr(Holding::watchdog_ms)))
      coils.set_watchdog_ms(word(addr(Holding::watchdog_ms)));
    if (touched(addr(Holding::heartbeat))) coils.write_heartbeat(word(addr(Holding::heartbeat)));
    if (const auto v = overlay(addr(Holding::slew_nT_per_s), coils.slew_nT_per_s())) {
      coils.set_slew_nT_per_s(*v);
    }
    if (const auto v = overlay(addr(Holding::settle_tolerance_nT), coils.settle_tolerance_nT())) {
      coils.set_settle_tolerance_nT(*v);
    }
    if (const auto v = overlay3(Holding::current_setpoint_A, coils.current_setpoint_A())) {
      coils.set_current_setpoint_A(*v);
    }
    if (const auto v = overlay3(Holding::coil_constant_nT_per_A, coils.coil_constant_nT_per_A())) {
      coils.set_coil_constant_nT_per_A(*v);
    }
    if (const auto v = overlay3(Holding::current_limit_A, coils.current_limit_A())) {
      coils.set_current_limit_A(*v);
    }
  }

  // --- input registers ---

  void fill_input(int a, int n) {
    const auto wants = [&](Input r, int size) { return a < addr(r) + size && addr(r) < a + n; };
    if (wants(Input::field_nT, 6))
      put_input(addr(Input::field_nT), pack_vec3_float32(coils.readback_nT()));
    if (wants(Input::current_A, 6))
      put_input(addr(Input::current_A), pack_vec3_float32(coils.current_A()));
    if (wants(Input::voltage_V, 6))
      put_input(addr(Input::voltage_V), pack_vec3_float32(coils.voltage_V()));
    if (wants(Input::status, 1)) map->tab_input_registers[addr(Input::status)] = coils.status();
    if (wants(Input::faults, 1)) map->tab_input_registers[addr(Input::faults)] = coils.faults();
    if (wants(Input::server_heartbeat, 1)) {
      map->tab_input_registers[addr(Input::server_heartbeat)] = coils.server_heartbeat();
    }
    if (wants(Input::uptime_s, 2)) {
      const Words2 w = pack_uint32(coils.uptime_s());
      std::copy(w.begin(), w.end(), map->tab_input_registers + addr(Input::uptime_s));
    }
    if (wants(Input::protocol_version, 1)) {
      map->tab_input_registers[addr(Input::protocol_version)] = sim::CoilSystem::kProtocolVersion;
    }
    const auto put_string = [&](Input r, const std::string& text) {
      const auto words =
          pack_string16(std::string_view(text).substr(0, 2 * kStringRegisters), kStringRegisters);
      std::copy(words.begin(), words.end(), map->tab_input_registers + addr(r));
    };
    if (wants(Input::model, kStringRegisters)) put_string(Input::model, coils.params().model);
    if (wants(Input::serial, kStringRegisters)) put_string(Input::serial, coils.params().serial);
  }
};

ModbusSimServer::ModbusSimServer(sim::CoilSystem& coils, std::string host, std::uint16_t port,
                                 int unit)
    : impl_(std::make_unique<Impl>(coils, std::move(host), port, unit)) {}

ModbusSimServer::~ModbusSimServer() { stop(); }

void ModbusSimServer::start() {
  if (impl_->running) return;
  {
    std::lock_guard lock(impl_->mutex);
    impl_->stop_requested = false;
    if (!impl_->refuse) impl_->bind_listener();
  }
  int fds[2];
  if (pipe2(fds, O_CLOEXEC | O_NONBLOCK) != 0) {
    const int err = errno;
    impl_->close_listener();
    throw std::system_error(err, std::generic_category(), "ModbusSimServer: pipe");
  }
  impl_->wake_r = fds[0];
  impl_->wake_w = fds[1];
  impl_->running = true;
  impl_->thread = std::thread([this] { impl_->loop(); });
}

void ModbusSimServer::stop() {
  if (!impl_->thread.joinable()) return;
  {
    std::lock_guard lock(impl_->mutex);
    impl_->stop_requested = true;
  }
  impl_->cv.notify_all();
  impl_->wake();
  impl_->thread.join();
  {
    std::lock_guard lock(impl_->mutex);
    impl_->running = false;
  }
  impl_->cv.notify_all();
  ::close(impl_->wake_r);
  ::close(impl_->wake_w);
  impl_->wake_r = impl_->wake_w = -1;
}

bool ModbusSimServer::running() const { return impl_->running; }
std::uint16_t ModbusSimServer::port() const { return impl_->port; }

std::string ModbusSimServer::uri() const {
  return "modbus-tcp://" + impl_->host + ":" + std::to_string(impl_->port) +
         "?unit=" + std::to_string(impl_->unit);
}

void ModbusSimServer::set_response_delay(std::chrono::milliseconds delay) {
  std::lock_guard lock(impl_->mutex);
  impl_->delay = delay;
}

void ModbusSimServer::drop_connections() {
  impl_->command([this] { ++impl_->drops_sent; });
}

void ModbusSimServer::refuse_connections(bool refuse) {
  impl_->command([this, refuse] { impl_->refuse = refuse; });
}

void ModbusSimServer::set_fault_schedule(std::shared_ptr<sim::FaultSchedule> schedule,
                                         const instruments::Clock& clock) {
  // Through the loop, so a schedule with an at_s edge re-arms the select timeout at once.
  impl_->command([&] {
    impl_->schedule = std::move(schedule);
    impl_->fault_clock = &clock;
  });
}

std::uint64_t ModbusSimServer::requests() const { return impl_->requests; }
std::size_t ModbusSimServer::clients() const { return impl_->clients; }

}  // namespace hb::modbus
