// The fault matrix: every fault `bench sim` can inject, one per run of the real
// `bench run` with the real Modbus and HMR2300 drivers, in real time. A transient fault ends
// in a completed run that shows what it survived; a persistent one in a failed run whose
// recorded cause names it. Either way the simulator, asked over Modbus afterwards, has its
// output off and no field. Each case prints one row of the fault → outcome table.
#include <fcntl.h>
#include <signal.h>
#include <spawn.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <mutex>
#include <nlohmann/json.hpp>
#include <sstream>
#include <thread>

#include "bench_sim_process.hpp"
#include "hb/instruments/coil_controller.hpp"
#include "hb/modbus/connection.hpp"
#include "hb/modbus/endpoint.hpp"
#include "hb/modbus/packing.hpp"
#include "hb/modbus/register_map.hpp"
#include "hb/sim/faults.hpp"
#include "test_resume_support.hpp"

namespace hb::e2e {
namespace {

using nlohmann::json;
using Clock = std::chrono::steady_clock;

// What the simulated controller reports once the run is over.
struct SimState {
  bool first_request_answered = false;  // the probe's very first request, no retry
  std::uint16_t status = 0;
  std::uint16_t faults = 0;
  instruments::Vec3 field_nT{};
  instruments::Vec3 setpoint_nT{};
};

double largest(const instruments::Vec3& v) {
  return std::max({std::abs(v[0]), std::abs(v[1]), std::abs(v[2])});
}

// Asks the simulator over Modbus, as any client would. A per-request fault still pending
// (the run never reached its request) makes the first request fail: no retries here. Then
// waits, bounded, for the listener (after refuse_connections) and for the field to decay.
SimState probe(const std::string& coil_uri) {
  namespace mb = hb::modbus;
  mb::ConnectionOptions options;
  options.response_timeout = std::chrono::milliseconds(500);
  options.max_retries = 0;
  mb::Connection c(mb::parse_endpoint_uri(coil_uri), options, "probe");
  SimState s;
  const auto status = [&] {
    const auto r = c.read_input_registers("status", mb::addr(mb::Input::status), 2);
    s.status = r[0];
    s.faults = r[1];
  };
  try {
    status();
    s.first_request_answered = true;
  } catch (const instruments::InstrumentError&) {
    const auto give_up = Clock::now() + std::chrono::seconds(15);
    for (bool ok = false; !ok;) {
      if (Clock::now() > give_up) throw;
      std::this_thread::sleep_for(std::chrono::milliseconds(100));
      try {
        status();
        ok = true;
      } catch (const instruments::InstrumentError&) {
        // still refused
      }
    }
  }
  const auto give_up = Clock::now() + std::chrono::seconds(5);
  do {
    s.field_nT =
        mb::unpack_vec3_float32(c.read_input_registers("field", mb::addr(mb::Input::field_nT), 6));
    if (largest(s.field_nT) < 50.0) break;
    std::this_thread::sleep_for(std::chrono::milliseconds(100));
  } while (Clock::now() < give_up);
  s.setpoint_nT = mb::unpack_vec3_float32(
      c.read_holding_registers("setpoint", mb::addr(mb::Holding::setpoint_nT), 6));
  status();
  return s;
}

struct FaultCase {
  const char* name;
  json fault;  // the sim.faults entry
  bool persistent;
  const char* cause;       // persistent: what runs.reason must say
  int min_bad_frames = 0;  // transient sensor faults: what the driver must have counted
  bool per_request = false;
};

// bench sim's clock starts before the run; the run's sweep spans about 4..11 s of it, so
// at_s 6 and the 40th Modbus request (the feeder writes 4 a second, the run about as many)
// land mid-run.
const FaultCase kCases[] = {
    {"drop_connection", {{"fault", "drop_connection"}, {"at_request", 40}}, false, "", 0, true},
    // Beyond the driver's 500 ms timeout, but answered before its one retry times out.
    {"late_reply",
     {{"fault", "late_reply"}, {"at_request", 40}, {"delay_ms", 800}},
     false,
     "",
     0,
     true},
    // Three in a row: an exception is never retried, and the watchdog feeder gives up after
    // three failed writes in a row, so whichever requests they hit, the run must fail.
    {"modbus_exception",
     {{"fault", "modbus_exception"}, {"at_s", 6.0}, {"count", 3}, {"code", 4}},
     true,
     "exception 4"},
    // The listener refuses new connections and resets the open one: which of the two the
    // driver meets last depends on timing, so either is the recorded cause.
    {"refuse_connections",
     {{"fault", "refuse_connections"}, {"at_s", 6.0}, {"for_s", 3.0}},
     true,
     "refused|reset by peer"},
    {"latch_fault",
     {{"fault", "latch_fault"}, {"at_s", 6.0}, {"bits", 8}},
     true,
     "latched faults: over-temperature"},
    {"interlock_open", {{"fault", "interlock_open"}, {"at_s", 6.0}}, true, "interlock open"},
    {"stop_server_heartbeat",
     {{"fault", "stop_server_heartbeat"}, {"at_s", 6.0}},
     true,
     "coil controller stopped (server heartbeat frozen at"},
    {"sensor_silent", {{"fault", "sensor_silent"}, {"at_s", 6.0}}, true, "no reading within"},
    // Line noise without a CR: the next frame arrives with a prefix the parser cuts off.
    // (Printable text with a letter would pass as a command reply, not a bad frame.)
    {"sensor_garbage",
     {{"fault", "sensor_garbage"}, {"at_s", 6.0}, {"bytes", "\x01\x02\x03\x7f"}},
     false,
     "",
     1},
    {"sensor_truncated",
     {{"fault", "sensor_truncated"}, {"at_s", 6.0}, {"count", 3}},
     false,
     "",
     3},
    {"sensor_flip_bytes",
     {{"fault", "sensor_flip_bytes"}, {"at_s", 6.0}, {"count", 3}},
     false,
     "",
     3},
    {"sensor_stuck", {{"fault", "sensor_stuck"}, {"at_s", 6.0}}, true, "sensor stuck: raw counts"},
    {"sensor_unplug",
     {{"fault", "sensor_unplug"}, {"at_s", 6.0}},
     true,
     "the DUT power relay is off"},
};

// gtest names a case by its fault, not by its bytes.
void PrintTo(const FaultCase& c, std::ostream* os) { *os << c.name; }

std::string vec_text(const instruments::Vec3& v) {
  char buf[96];
  std::snprintf(buf, sizeof buf, "(%.1f, %.1f, %.1f)", v[0], v[1], v[2]);
  return buf;
}

class FaultMatrix : public ProcessTest, public ::testing::WithParamInterface<FaultCase> {
 protected:
  static void TearDownTestSuite() {
    std::lock_guard lock(table_mutex_);
    if (table_.empty()) return;
    std::printf("\nfault | trigger | outcome | exit | recorded cause | simulator after\n");
    for (const auto& row : table_) std::printf("%s\n", row.c_str());
    table_.clear();
  }
  static void add_row(const std::string& row) {
    std::printf("fault-matrix: %s\n", row.c_str());
    std::lock_guard lock(table_mutex_);
    table_.push_back(row);
  }

 private:
  static inline std::mutex table_mutex_;
  static inline std::vector<std::string> table_;
};

TEST_P(FaultMatrix, EndsRecoveredOrSafeWithTheCauseRecorded) {
  const FaultCase& c = GetParam();
  json sim = {{"seed", 3}, {"coil", {{"tau_s", 0.05}}}, {"faults", json::array({c.fault})}};
  spit(dir_ / "sim.json", json{{"sim", sim}}.dump());
  SimProcess server(dir_, (dir_ / "sim.json").string());
  ASSERT_EQ(server.faults(), 1);

  const auto r = bench("run " + quote(repo("recipes/fault-matrix.json")) + " --coil " +
                       quote(server.coil_uri()) + " --mag " + quote(server.mag_uri()) +
                       " --power coil-relay --db bench.db --quiet");
  const SimState after = probe(server.coil_uri());

  Query q(dir_ / "bench.db");
  const std::string status = q.text("SELECT status FROM runs WHERE id = 1");
  const std::string reason = q.text("SELECT reason FROM runs WHERE id = 1");
  const std::string link = q.text("SELECT message FROM events WHERE kind = 'sensor-link'");
  const std::string last_kind = q.text("SELECT kind FROM events ORDER BY id DESC");
  const int bad_frames = std::atoi(link.substr(link.find("frames, ") + 8).c_str());
  const bool output_off = (after.status & modbus::kStatusOutputOn) == 0;
  const bool watchdog_tripped =
      (after.faults & static_cast<std::uint16_t>(instruments::CoilFault::watchdog)) != 0;

  // The row first, so a failing case still shows what happened.
  std::ostringstream trigger;
  for (const auto& [key, value] : c.fault.items())
    if (key != "fault") trigger << (trigger.tellp() > 0 ? " " : "") << key << "=" << value.dump();
  std::ostringstream row;
  row << c.name << " | " << trigger.str() << " | " << status << " | " << r.exit_code << " | "
      << (c.persistent ? reason : link + (c.per_request ? "; fault spent by the run" : ""))
      << " | output " << (output_off ? "off" : "ON") << ", field " << vec_text(after.field_nT)
      << " nT, setpoint " << vec_text(after.setpoint_nT) << " nT"
      << (after.faults ? ", faults: " + instruments::describe_faults(after.faults) : "");
  add_row(row.str());

  if (c.persistent) {
    EXPECT_EQ(r.exit_code, 3) << r.out << r.err;
    EXPECT_EQ(status, "failed");
    // `cause` may name alternatives, separated by '|'.
    const std::string causes = c.cause;
    bool named = false;
    for (std::size_t from = 0; from <= causes.size();) {
      const std::size_t bar = std::min(causes.find('|', from), causes.size());
      named = named || reason.find(causes.substr(from, bar - from)) != std::string::npos;
      from = bar + 1;
    }
    EXPECT_TRUE(named) << "the reason names none of '" << c.cause << "': " << reason;
    EXPECT_EQ(q.text("SELECT count(*) FROM events WHERE kind = 'failed'"), "1");
    EXPECT_EQ(q.text("SELECT count(*) FROM steps WHERE status = 'failed'"), "1");
  } else {
    EXPECT_TRUE(r.exit_code == 0 || r.exit_code == 1) << r.exit_code << r.out << r.err;
    EXPECT_EQ(status, "completed") << reason;
    EXPECT_EQ(q.text("SELECT count(*) FROM steps WHERE status = 'completed'"), "9");
    EXPECT_GE(bad_frames, c.min_bad_frames) << link;
    // The run made the faulty request its own: nothing is left pending for the probe.
    if (c.per_request) {
      EXPECT_TRUE(after.first_request_answered);
    }
  }
  EXPECT_EQ(last_kind, "safe-state");
  // The simulator's own account: output off and no field. The setpoint is zero unless the
  // host could not reach the controller, whose watchdog then did the same.
  EXPECT_TRUE(output_off) << row.str();
  EXPECT_LT(largest(after.field_nT), 50.0) << row.str();
  if (largest(after.setpoint_nT) != 0.0) {
    EXPECT_TRUE(watchdog_tripped) << row.str();
    EXPECT_EQ(q.text("SELECT count(*) FROM events WHERE kind = 'safe-state' AND message LIKE "
                     "'zero field failed%'"),
              "1");
  }
  if (watchdog_tripped) {
    EXPECT_STREQ(c.name, "refuse_connections") << row.str();
  }
}

TEST(FaultMatrixCases, CoverEveryInjectableFault) {
  for (const sim::FaultKind kind : sim::all_fault_kinds()) {
    const auto n = std::count_if(std::begin(kCases), std::end(kCases), [&](const FaultCase& c) {
      return c.fault.at("fault") == sim::to_string(kind);
    });
    EXPECT_EQ(n, 1) << sim::to_string(kind);
  }
  EXPECT_EQ(std::size(kCases), sim::all_fault_kinds().size());
}

INSTANTIATE_TEST_SUITE_P(EveryInjectableFault, FaultMatrix, ::testing::ValuesIn(kCases),
                         [](const ::testing::TestParamInfo<FaultCase>& info) {
                           return std::string(info.param.name);
                         });

}  // namespace
}  // namespace hb::e2e
