#pragma once
// A listening TCP socket for the simulators that serve over TCP with a loop of their own (the
// Modbus servers of the coil controller and of the chamber).
#include <cstdint>
#include <string>

namespace hb::sim {

struct TcpListener {
  int fd = -1;
  std::uint16_t port = 0;  // the one bound: the asked port, or the kernel's pick for 0
};

// Binds HOST:PORT (a name or an address, v4 or v6) and listens; std::system_error naming
// `who` when neither works. The socket is close-on-exec: a child process (mbpoll in the tests)
// must not keep the port open.
TcpListener tcp_listen(const std::string& host, std::uint16_t port, const std::string& who);

}  // namespace hb::sim
