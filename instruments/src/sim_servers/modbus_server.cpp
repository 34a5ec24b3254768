#include "hb/sim/modbus_server.hpp"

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

#include "hb/sim/sensor_model.hpp"
#include "modbus_register_bank.hpp"
#include "tcp_listen.hpp"

namespace hb::sim {

namespace {

using Vec3 = instruments::Vec3;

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

struct ModbusServer::Impl {
  sim::CoilSystem& coils;
  std::string host;
  std::uint16_t port;
  int unit;

  modbus_t* ctx = nullptr;  // framing only: each client's socket is set before use
  std::optional<detail::ModbusRegisterBank> bank;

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
    if (ctx == nullptr) {
      throw std::system_error(errno, std::generic_category(), "ModbusServer: libmodbus");
    }
    modbus_set_error_recovery(ctx, MODBUS_ERROR_RECOVERY_NONE);
    bank.emplace(coils, unit, modbus_get_header_length(ctx));
  }

  ~Impl() {
    bank.reset();
    modbus_free(ctx);
  }

  // --- sockets ---

  void bind_listener() {
    const TcpListener l = tcp_listen(host, port, "ModbusServer");
    listen_fd = l.fd;
    port = l.port;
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
                       : bank->answer(ctx, req, len);
    if (rc < 0) close_client(fd);
  }
};

ModbusServer::ModbusServer(sim::CoilSystem& coils, std::string host, std::uint16_t port, int unit)
    : impl_(std::make_unique<Impl>(coils, std::move(host), port, unit)) {}

ModbusServer::~ModbusServer() { stop(); }

void ModbusServer::start() {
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
    throw std::system_error(err, std::generic_category(), "ModbusServer: pipe");
  }
  impl_->wake_r = fds[0];
  impl_->wake_w = fds[1];
  impl_->running = true;
  impl_->thread = std::thread([this] { impl_->loop(); });
}

void ModbusServer::stop() {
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

bool ModbusServer::running() const { return impl_->running; }
std::uint16_t ModbusServer::port() const { return impl_->port; }

std::string ModbusServer::uri() const {
  return "modbus-tcp://" + impl_->host + ":" + std::to_string(impl_->port) +
         "?unit=" + std::to_string(impl_->unit);
}

void ModbusServer::set_response_delay(std::chrono::milliseconds delay) {
  std::lock_guard lock(impl_->mutex);
  impl_->delay = delay;
}

void ModbusServer::drop_connections() {
  impl_->command([this] { ++impl_->drops_sent; });
}

void ModbusServer::refuse_connections(bool refuse) {
  impl_->command([this, refuse] { impl_->refuse = refuse; });
}

void ModbusServer::set_fault_schedule(std::shared_ptr<sim::FaultSchedule> schedule,
                                      const instruments::Clock& clock) {
  // Through the loop, so a schedule with an at_s edge re-arms the select timeout at once.
  impl_->command([&] {
    impl_->schedule = std::move(schedule);
    impl_->fault_clock = &clock;
  });
}

std::uint64_t ModbusServer::requests() const { return impl_->requests; }
std::size_t ModbusServer::clients() const { return impl_->clients; }

}  // namespace hb::sim
