#pragma once
// A CoilSystem on the real clock behind a ModbusServer on an ephemeral loopback port, and a
// raw libmodbus client for requests the driver would never send.
#include <gtest/gtest.h>
#include <modbus/modbus.h>

#include <chrono>
#include <memory>
#include <string>

#include "../test_support.hpp"
#include "hb/instruments/clock.hpp"
#include "hb/modbus/coil_controller.hpp"
#include "hb/sim/coil_system.hpp"
#include "hb/sim/modbus_server.hpp"

namespace hb::modbus::testing {

using hb::test::wait_until;

class RawClient {
 public:
  explicit RawClient(std::uint16_t port, int unit = 1) : ctx_(modbus_new_tcp("127.0.0.1", port)) {
    modbus_set_slave(ctx_, unit);
    modbus_set_response_timeout(ctx_, 1, 0);
    if (modbus_connect(ctx_) != 0) ADD_FAILURE() << "raw connect: " << modbus_strerror(errno);
  }
  RawClient(const RawClient&) = delete;
  RawClient& operator=(const RawClient&) = delete;
  ~RawClient() {
    modbus_close(ctx_);
    modbus_free(ctx_);
  }
  modbus_t* get() const { return ctx_; }

 private:
  modbus_t* ctx_;
};

class SimServerTest : public ::testing::Test {
 protected:
  SimServerTest()
      : clock_(instruments::make_real_clock()),
        coils_(sim::CoilParams{}, *clock_, 7),
        server_(coils_) {
    server_.start();
  }

  TcpEndpoint endpoint() const { return {"127.0.0.1", server_.port(), 1}; }

  std::unique_ptr<ModbusCoilController> driver(
      std::chrono::milliseconds timeout = std::chrono::milliseconds{300}) {
    return std::make_unique<ModbusCoilController>(endpoint(), *clock_,
                                                  ConnectionOptions{timeout, 1});
  }

  std::unique_ptr<instruments::Clock> clock_;
  sim::CoilSystem coils_;
  sim::ModbusServer server_;
};

}  // namespace hb::modbus::testing
