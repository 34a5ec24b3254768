// The driver's overhead over bare libmodbus for one set-field-and-read-back cycle, against one
// ModbusServer on loopback (both sides do the same two requests: FC16 HR 0-5, FC04 IR 0-5).
#include <benchmark/benchmark.h>
#include <modbus/modbus.h>

#include <memory>

#include "hb/instruments/clock.hpp"
#include "hb/modbus/coil_controller.hpp"
#include "hb/modbus/packing.hpp"
#include "hb/sim/coil_system.hpp"
#include "hb/sim/modbus_server.hpp"

namespace {

struct Bench {
  std::unique_ptr<hb::instruments::Clock> clock = hb::instruments::make_real_clock();
  hb::sim::CoilSystem coils{hb::sim::CoilParams{}, *clock, 1};
  hb::sim::ModbusServer server{coils};
  Bench() { server.start(); }
};

Bench& bench() {
  static Bench b;
  return b;
}

// Setpoints alternate so every write changes the device state.
hb::instruments::Vec3 setpoint(std::int64_t i) {
  const double x = static_cast<double>(i % 1000);
  return {x, -x, 0.5 * x};
}

void BM_DriverSetFieldReadback(benchmark::State& state) {
  Bench& b = bench();
  hb::modbus::ModbusCoilController coil(hb::modbus::TcpEndpoint{"127.0.0.1", b.server.port(), 1},
                                        *b.clock);
  coil.field_limit_nT();  // connect and cache the limit outside the timed loop
  std::int64_t i = 0;
  for (auto _ : state) {
    coil.set_field(setpoint(i++));
    benchmark::DoNotOptimize(coil.read_field());
  }
}
BENCHMARK(BM_DriverSetFieldReadback)->UseRealTime();

void BM_BareLibmodbusWriteRead(benchmark::State& state) {
  Bench& b = bench();
  modbus_t* ctx = modbus_new_tcp("127.0.0.1", b.server.port());
  modbus_set_slave(ctx, 1);
  if (modbus_connect(ctx) != 0) {
    state.SkipWithError(modbus_strerror(errno));
    modbus_free(ctx);
    return;
  }
  std::uint16_t readback[6];
  std::int64_t i = 0;
  for (auto _ : state) {
    const hb::modbus::Words6 words = hb::modbus::pack_vec3_float32(setpoint(i++));
    if (modbus_write_registers(ctx, 0, 6, words.data()) != 6 ||
        modbus_read_input_registers(ctx, 0, 6, readback) != 6) {
      state.SkipWithError(modbus_strerror(errno));
      break;
    }
    benchmark::DoNotOptimize(hb::modbus::unpack_vec3_float32(readback));
  }
  modbus_close(ctx);
  modbus_free(ctx);
}
BENCHMARK(BM_BareLibmodbusWriteRead)->UseRealTime();

}  // namespace

BENCHMARK_MAIN();
