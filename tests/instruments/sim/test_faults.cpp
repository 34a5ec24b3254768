// Scheduled fault injection: parsing of sim.faults, the FaultSchedule, and the device faults
// of the in-process bench on the virtual clock.
#include <gtest/gtest.h>

#include <atomic>
#include <cmath>
#include <thread>

#include <nlohmann/json.hpp>

#include "hb/instruments/coil_controller.hpp"
#include "hb/sim/faults.hpp"
#include "hb/sim/sim_config.hpp"
#include "hb/sim/sim_instruments.hpp"

namespace hb::sim {
namespace {

using instruments::InstrumentError;
using nlohmann::json;

std::string error_of(const std::string& faults) {
  try {
    sim_config_from_json(json::parse(R"({"faults": )" + faults + "}"), "bench.json");
  } catch (const common::JsonError& e) {
    return e.what();
  }
  return "no error";
}

std::vector<FaultSpec> parse(const std::string& faults) {
  return sim_config_from_json(json::parse(R"({"faults": )" + faults + "}"), "bench.json").faults;
}

TEST(FaultConfig, EveryFaultParses) {
  const auto f = parse(R"([
    {"fault": "drop_connection", "at_request": 120},
    {"fault": "late_reply", "at_request": 200, "delay_ms": 800, "count": 2},
    {"fault": "modbus_exception", "at_request": 300, "code": 4, "count": 1},
    {"fault": "refuse_connections", "at_s": 5.0, "for_s": 1.5},
    {"fault": "latch_fault", "at_s": 4.0, "bits": 8},
    {"fault": "interlock_open", "at_s": 4.0},
    {"fault": "stop_server_heartbeat", "at_s": 4},
    {"fault": "sensor_silent", "at_s": 6.0, "for_s": 2},
    {"fault": "sensor_garbage", "at_s": 6.0, "bytes": "xx\r12"},
    {"fault": "sensor_truncated", "at_s": 6.0, "count": 3},
    {"fault": "sensor_flip_bytes", "at_request": 7, "count": 3},
    {"fault": "sensor_stuck", "at_s": 0},
    {"fault": "sensor_unplug", "at_s": 6.5}
  ])");
  ASSERT_EQ(f.size(), 13u);
  ASSERT_EQ(all_fault_kinds().size(), 13u);
  for (std::size_t i = 0; i < f.size(); ++i) EXPECT_EQ(f[i].kind, all_fault_kinds()[i]) << i;
  EXPECT_EQ(f[0].at_request, 120u);
  EXPECT_FALSE(f[0].at_s);
  EXPECT_EQ(f[0].count, 1u);  // the default
  EXPECT_EQ(f[1].delay_ms, 800);
  EXPECT_EQ(f[1].count, 2u);
  EXPECT_EQ(f[2].code, 4);
  EXPECT_EQ(f[3].at_s, 5.0);
  EXPECT_FALSE(f[3].at_request);
  EXPECT_EQ(f[3].for_s, 1.5);
  EXPECT_EQ(f[4].bits, 8);
  EXPECT_FALSE(f[5].for_s);  // for good
  EXPECT_EQ(f[6].at_s, 4.0);
  EXPECT_EQ(f[7].for_s, 2.0);
  EXPECT_EQ(f[8].bytes, "xx\r12");
  EXPECT_EQ(f[9].count, 3u);
  EXPECT_EQ(f[10].at_request, 7u);
  EXPECT_EQ(f[11].at_s, 0.0);
  EXPECT_EQ(f[12].at_s, 6.5);
  for (const FaultKind k : all_fault_kinds()) {
    EXPECT_EQ(fault_kind_from_string(to_string(k)), k);
  }
  EXPECT_TRUE(sim_config_from_json(json::object(), "bench.json").faults.empty());
}

TEST(FaultConfig, ErrorsNameTheFileAndThePath) {
  EXPECT_EQ(error_of(R"([{"fault": "drop_connection", "at_request": 1},
                         {"fault": "late_reply", "at_request": 2, "delay_ms": 5},
                         {"fault": "x", "at_s": 1}])"),
            "bench.json: sim.faults[2].fault: unknown fault 'x' (drop_connection, late_reply, "
            "modbus_exception, refuse_connections, latch_fault, interlock_open, "
            "stop_server_heartbeat, sensor_silent, sensor_garbage, sensor_truncated, "
            "sensor_flip_bytes, sensor_stuck, sensor_unplug)");
  EXPECT_EQ(error_of(R"([{"fault": "drop_connection", "at_request": 1, "bits": 3}])"),
            "bench.json: sim.faults[0]: unknown key 'bits' for drop_connection (fault, "
            "at_request, at_s, count)");
  EXPECT_EQ(error_of(R"([{"fault": "latch_fault", "at_s": 1, "bits": 8, "for_s": 2}])"),
            "bench.json: sim.faults[0]: unknown key 'for_s' for latch_fault (fault, at_request, "
            "at_s, bits)");
  EXPECT_EQ(error_of(R"([{"fault": "sensor_stuck", "at_s": 1, "count": 2}])"),
            "bench.json: sim.faults[0]: unknown key 'count' for sensor_stuck (fault, at_request, "
            "at_s, for_s)");
  EXPECT_EQ(error_of(R"([{"fault": "interlock_open"}])"),
            "bench.json: sim.faults[0]: give exactly one trigger: at_request or at_s");
  EXPECT_EQ(error_of(R"([{"fault": "interlock_open", "at_s": 1, "at_request": 2}])"),
            "bench.json: sim.faults[0]: give exactly one trigger: at_request or at_s");
  EXPECT_EQ(error_of(R"([{"fault": "latch_fault", "at_s": 1}])"),
            "bench.json: sim.faults[0]: missing key 'bits' for latch_fault");
  EXPECT_EQ(error_of(R"([{"fault": "late_reply", "at_request": 3}])"),
            "bench.json: sim.faults[0]: missing key 'delay_ms' for late_reply");
  EXPECT_EQ(error_of(R"([{"fault": "modbus_exception", "at_request": 3, "code": 12}])"),
            "bench.json: sim.faults[0].code: must be an integer 1..11");
  EXPECT_EQ(error_of(R"([{"fault": "latch_fault", "at_s": 1, "bits": 65536}])"),
            "bench.json: sim.faults[0].bits: must be an integer 1..65535");
  EXPECT_EQ(error_of(R"([{"fault": "drop_connection", "at_request": 0}])"),
            "bench.json: sim.faults[0].at_request: must be an integer 1 or more");
  EXPECT_EQ(error_of(R"([{"fault": "drop_connection", "at_request": 2.5}])"),
            "bench.json: sim.faults[0].at_request: must be an integer");
  EXPECT_EQ(error_of(R"([{"fault": "drop_connection", "at_request": 2, "count": 0}])"),
            "bench.json: sim.faults[0].count: must be an integer 1 or more");
  EXPECT_EQ(error_of(R"([{"fault": "sensor_silent", "at_s": -1}])"),
            "bench.json: sim.faults[0].at_s: must be >= 0");
  EXPECT_EQ(error_of(R"([{"fault": "sensor_silent", "at_s": 1, "for_s": 0}])"),
            "bench.json: sim.faults[0].for_s: must be > 0");
  EXPECT_EQ(error_of(R"([{"fault": "sensor_garbage", "at_s": 1, "bytes": ""}])"),
            "bench.json: sim.faults[0].bytes: must not be empty");
  EXPECT_EQ(error_of(R"([{"at_s": 1}])"), "bench.json: sim.faults[0].fault: is required");
  EXPECT_EQ(error_of(R"([{"fault": 3, "at_s": 1}])"),
            "bench.json: sim.faults[0].fault: must be a string, not a number");
  EXPECT_EQ(error_of(R"([3])"), "bench.json: sim.faults[0]: must be an object, not a number");
  EXPECT_EQ(error_of(R"({"fault": "sensor_unplug"})"),
            "bench.json: sim.faults: must be an array, not an object");
}

FaultSpec spec(FaultKind kind) {
  FaultSpec f;
  f.kind = kind;
  return f;
}

FaultSpec at_request(FaultKind kind, std::uint64_t n, std::uint64_t count = 1) {
  FaultSpec f = spec(kind);
  f.at_request = n;
  f.count = count;
  return f;
}

FaultSpec at_s(FaultKind kind, double t, std::optional<double> for_s = std::nullopt) {
  FaultSpec f = spec(kind);
  f.at_s = t;
  f.for_s = for_s;
  return f;
}

TEST(FaultSchedule, PerRequestFaultsFireOnTheirRequestCountTimes) {
  FaultSchedule s(
      {at_request(FaultKind::drop_connection, 3, 2), at_request(FaultKind::modbus_exception, 4)});
  std::vector<std::vector<FaultKind>> seen;
  for (int i = 0; i < 6; ++i) {
    std::vector<FaultKind> kinds;
    for (const auto& f : s.on_request(0.0)) kinds.push_back(f.kind);
    seen.push_back(kinds);
  }
  using K = FaultKind;
  const std::vector<std::vector<K>> expected{
      {}, {}, {K::drop_connection}, {K::drop_connection, K::modbus_exception}, {}, {}};
  EXPECT_EQ(seen, expected);
  EXPECT_EQ(s.requests(), 6u);
  EXPECT_EQ(s.fired(0), 2u);
  EXPECT_EQ(s.fired(1), 1u);
}

TEST(FaultSchedule, TimedPerRequestFaultsTakeTheFirstRequestsAfterTheirTime) {
  FaultSpec late = at_s(FaultKind::late_reply, 2.0);
  late.count = 2;
  FaultSchedule s({late});
  EXPECT_TRUE(s.on_request(1.9).empty());
  EXPECT_EQ(s.on_request(2.0).size(), 1u);
  EXPECT_EQ(s.on_request(9.0).size(), 1u);
  EXPECT_TRUE(s.on_request(9.1).empty());
  // Per-request faults are never edges.
  EXPECT_TRUE(s.take_due(all_fault_kinds(), 10.0).empty());
}

TEST(FaultSchedule, EdgesFireOnceAtTheirTimeAndEndAfterForS) {
  FaultSchedule s({at_s(FaultKind::sensor_silent, 1.0, 0.5), at_s(FaultKind::latch_fault, 2.0)});
  const std::array silent{FaultKind::sensor_silent};
  EXPECT_EQ(s.next_due_s(all_fault_kinds()), 1.0);
  EXPECT_TRUE(s.take_due(all_fault_kinds(), 0.99).empty());
  auto e = s.take_due(silent, 1.0);
  ASSERT_EQ(e.size(), 1u);
  EXPECT_TRUE(e[0].starts);
  EXPECT_TRUE(s.take_due(silent, 1.2).empty());
  EXPECT_EQ(s.next_due_s(silent), 1.5);  // the end of the silence
  e = s.take_due(silent, 1.5);
  ASSERT_EQ(e.size(), 1u);
  EXPECT_FALSE(e[0].starts);
  EXPECT_FALSE(s.next_due_s(silent));
  // Kinds not asked for stay pending: the latch is still there for another consumer.
  e = s.take_due(all_fault_kinds(), 3.0);
  ASSERT_EQ(e.size(), 1u);
  EXPECT_EQ(e[0].fault.kind, FaultKind::latch_fault);
  EXPECT_TRUE(s.take_due(all_fault_kinds(), 100.0).empty());
  EXPECT_EQ(s.fired(0), 2u);
  EXPECT_EQ(s.fired(1), 1u);
}

TEST(FaultSchedule, RequestTriggeredEdgesFireOnceTheCountIsReached) {
  FaultSchedule s({at_request(FaultKind::interlock_open, 2)});
  s.on_request(0.0);
  EXPECT_TRUE(s.take_due(all_fault_kinds(), 0.0).empty());
  s.on_request(0.0);
  EXPECT_EQ(s.take_due(all_fault_kinds(), 0.0).size(), 1u);
  s.on_request(0.0);
  EXPECT_TRUE(s.take_due(all_fault_kinds(), 0.0).empty());
  EXPECT_FALSE(s.next_due_s(all_fault_kinds()));  // a request trigger has no time
}

// Consumers racing on one schedule (the Modbus server, the pty and the world in `bench sim`)
// see each request fault `count` times in all and each edge once.
TEST(FaultSchedule, ConcurrentConsumersShareEveryFiringExactlyOnce) {
  FaultSchedule s(
      {at_request(FaultKind::drop_connection, 10, 25), at_s(FaultKind::sensor_stuck, 0.5)});
  std::atomic<int> drops{0}, edges{0};
  std::vector<std::thread> threads;
  for (int t = 0; t < 4; ++t) {
    threads.emplace_back([&] {
      for (int i = 0; i < 100; ++i) {
        drops += static_cast<int>(s.on_request(1.0).size());
        edges += static_cast<int>(s.take_due(all_fault_kinds(), 1.0).size());
      }
    });
  }
  for (auto& th : threads) th.join();
  EXPECT_EQ(s.requests(), 400u);
  EXPECT_EQ(drops.load(), 25);
  EXPECT_EQ(edges.load(), 1);
}

// --- the in-process bench on the virtual clock ---

struct Bench {
  explicit Bench(std::vector<FaultSpec> faults) : config(make_config(std::move(faults))) {}
  static SimConfig make_config(std::vector<FaultSpec> faults) {
    SimConfig c;
    c.faults = std::move(faults);
    return c;
  }
  SimConfig config;
  std::unique_ptr<instruments::Clock> clock = instruments::make_virtual_clock();
  SimWorld world{config, *clock};
  SimCoilController coil{world};
  SimMagnetometer mag{world};
  SimPowerSwitch power{world};
};

TEST(InProcessFaults, LatchFaultAtTimeDropsOutputOnTheVirtualClock) {
  FaultSpec latch = at_s(FaultKind::latch_fault, 4.0);
  latch.bits = static_cast<std::uint16_t>(instruments::CoilFault::over_temperature);
  Bench b({latch});
  b.coil.set_field({20000.0, 0.0, 0.0});
  b.coil.set_output(true);
  b.mag.configure({10.0, instruments::OutputFormat::ascii});
  b.mag.start_stream();
  // Readings from 0 to 6 s: the sensor sees the field until 4 s, then its decay (τ 0.3 s).
  const auto samples = b.mag.read(60, 1.0);
  EXPECT_TRUE(b.coil.status().any_fault);
  EXPECT_FALSE(b.coil.status().output_on);
  EXPECT_EQ(b.coil.status().faults, latch.bits);
  const auto near_x = [&](double t_s) {
    for (const auto& s : samples) {
      if (std::abs(s.t_s - t_s) < 1e-9) return s.field_nT[0];
    }
    ADD_FAILURE() << "no reading at " << t_s;
    return 0.0;
  };
  // A = 0.9599 on x: about 19 200 nT plus B0 while on, close to B0 (-623) 1.5 s after.
  EXPECT_GT(near_x(3.9), 18000.0);
  EXPECT_LT(near_x(5.5), 500.0);
  EXPECT_EQ(b.world.faults->fired(0), 1u);
  // A latched fault refuses output enable until reset, and the reset clears it.
  EXPECT_THROW(b.coil.set_output(true), InstrumentError);
  b.coil.reset_faults();
  EXPECT_NO_THROW(b.coil.set_output(true));
}

TEST(InProcessFaults, InterlockOpenAtTimeGoesSafeAndStays) {
  Bench b({at_s(FaultKind::interlock_open, 1.0)});
  b.coil.set_field({1000.0, 0.0, 0.0});
  b.coil.set_output(true);
  b.clock->sleep_for(1.5);
  const auto st = b.coil.status();
  EXPECT_FALSE(st.output_on);
  EXPECT_FALSE(st.interlock_ok);
  EXPECT_EQ(b.world.coil.setpoint_nT(), (Vec3{0.0, 0.0, 0.0}));
  b.coil.reset_faults();
  EXPECT_THROW(b.coil.set_output(true), InstrumentError);  // the door is still open
}

TEST(InProcessFaults, SilentSensorTimesOutThenResumesAfterForS) {
  Bench b({at_s(FaultKind::sensor_silent, 1.0, 3.0)});
  b.mag.configure({10.0, instruments::OutputFormat::ascii});
  b.mag.start_stream();
  EXPECT_EQ(b.mag.read(10, 0.5).size(), 10u);  // 0.0-0.9 s
  try {
    b.mag.read(1, 2.0);
    ADD_FAILURE() << "a silent sensor answered";
  } catch (const InstrumentError& e) {
    EXPECT_EQ(e.operation(), "read");
  }
  EXPECT_NEAR(b.clock->now_s(), 0.9 + 2.0, 1e-9);  // the deadline counts from the last reading
  const auto after = b.mag.read(1, 2.0);           // silence ends at 4.0 s
  ASSERT_EQ(after.size(), 1u);
  EXPECT_NEAR(after[0].t_s, 4.0, 1e-9);
  EXPECT_FALSE(b.world.sensor.silent());
}

TEST(InProcessFaults, StuckSensorRepeatsItsLastReadingExactly) {
  Bench b({at_s(FaultKind::sensor_stuck, 1.0)});
  b.mag.configure({20.0, instruments::OutputFormat::binary});
  b.mag.start_stream();
  const auto before = b.mag.read(20, 0.5);  // 0.00-0.95 s: noise makes them differ
  std::size_t distinct = 0;
  for (std::size_t i = 1; i < before.size(); ++i) distinct += before[i].raw != before[i - 1].raw;
  EXPECT_GT(distinct, 5u);
  const auto stuck = b.mag.read(20, 0.5);
  for (const auto& s : stuck) {
    EXPECT_EQ(s.raw, before.back().raw);
    EXPECT_EQ(s.field_nT, before.back().field_nT);
    EXPECT_TRUE(s.valid);
  }
  b.coil.set_field({5000.0, 0.0, 0.0});  // not even a field change moves it
  b.coil.set_output(true);
  EXPECT_EQ(b.mag.read(5, 0.5).back().raw, before.back().raw);
}

TEST(InProcessFaults, UnplugTurnsTheRelayOffMidRead) {
  Bench b({at_s(FaultKind::sensor_unplug, 0.5)});
  b.mag.configure({10.0, instruments::OutputFormat::ascii});
  b.mag.start_stream();
  try {
    b.mag.read(20, 1.0);
    ADD_FAILURE() << "an unplugged sensor kept sending";
  } catch (const InstrumentError& e) {
    EXPECT_EQ(e.operation(), "read");
  }
  EXPECT_FALSE(b.power.power());
  EXPECT_FALSE(b.world.sensor.powered());
  EXPECT_NEAR(b.clock->now_s(), 0.4 + 1.0, 1e-9);  // the last reading was at 0.4 s
}

// In process a fault fires at the first adapter call at or after its at_s.
TEST(InProcessFaults, StopServerHeartbeatFreezesItAtTheFirstCallAfterItsTime) {
  Bench b({at_s(FaultKind::stop_server_heartbeat, 0.5)});
  b.clock->sleep_for(0.4);
  b.coil.status();
  EXPECT_EQ(b.world.coil.server_heartbeat(), 40);  // 10 ms control cycles
  b.clock->sleep_for(0.6);
  b.coil.status();
  const auto frozen = b.world.coil.server_heartbeat();
  EXPECT_EQ(frozen, 100);
  b.clock->sleep_for(1.0);
  b.coil.status();
  EXPECT_EQ(b.world.coil.server_heartbeat(), frozen);
}

}  // namespace
}  // namespace hb::sim
