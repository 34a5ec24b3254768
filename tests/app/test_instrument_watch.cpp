// What a front end learns of the instruments without talking to them: the decorators of
// watch_instruments() forward every call unchanged and tell the observer, and the idle monitor
// polls idle instruments while it holds the instrument lease.
#include <gtest/gtest.h>

#include <chrono>
#include <mutex>
#include <thread>

#include "hb/app/instrument_lease.hpp"
#include "hb/app/instrument_watch.hpp"
#include "hb/instruments/types.hpp"
#include "run_fixture.hpp"

namespace hb::test {
namespace {

// Notes what it is told; the idle monitor tells it from its own thread.
class Notes final : public InstrumentObserver {
 public:
  void coil_identity(const Identity& id) override {
    note([&] { coil_id = id; });
  }
  void coil_status(const CoilStatus& s) override {
    note([&] { status = s; });
  }
  void coil_readback(const app::Vec3& v) override {
    note([&] { readback = v; });
  }
  void coil_setpoint(const app::Vec3& v) override {
    note([&] { setpoint = v; });
  }
  void coil_output(bool on) override {
    note([&] { output = on; });
  }
  void coil_error(const std::string& e) override {
    note([&] { coil_err = e; });
  }
  void mag_identity(const Identity& id) override {
    note([&] { mag_id = id; });
  }
  void mag_reading(const MagSample& m) override {
    note([&] {
      reading = m;
      ++readings;
    });
  }
  void mag_error(const std::string& e) override {
    note([&] { mag_err = e; });
  }
  void power(bool on) override {
    note([&] { power_on = on; });
  }
  void power_error(const std::string& e) override {
    note([&] { power_err = e; });
  }

  std::mutex mutex;
  std::optional<Identity> coil_id, mag_id;
  std::optional<CoilStatus> status;
  std::optional<app::Vec3> readback, setpoint;
  std::optional<bool> output, power_on;
  std::optional<MagSample> reading;
  std::size_t readings = 0;
  std::string coil_err, mag_err, power_err;

 private:
  template <typename F>
  void note(F&& f) {
    std::lock_guard lock(mutex);
    f();
  }
};

InstrumentSet watched(Notes& notes) {
  InstrumentOptions o;
  o.seed = 7;
  o.wrap = [&notes](InstrumentSet& set) { watch_instruments(set, notes); };
  return make_instruments(Configuration{}, o);
}

TEST(InstrumentWatch, TellsTheObserverWhatEachCallReadOrSet) {
  Notes notes;
  auto set = watched(notes);
  const Identity coil = set.coil->identify();
  EXPECT_EQ(notes.coil_id->serial, coil.serial);
  const app::Vec3 target{1000.0, -2000.0, 3000.0};
  set.coil->set_output(true);
  set.coil->set_field(target);
  EXPECT_EQ(notes.output, true);
  EXPECT_EQ(notes.setpoint, target);
  const auto status = set.coil->status();
  EXPECT_EQ(notes.status->output_on, status.output_on);
  const app::Vec3 field = set.coil->read_field();
  EXPECT_EQ(notes.readback, field);

  ASSERT_TRUE(set.power);
  const bool on = set.power->power();
  EXPECT_EQ(notes.power_on, on);

  const Identity mag = set.magnetometer->identify();
  EXPECT_EQ(notes.mag_id->serial, mag.serial);
  set.magnetometer->configure({});
  set.magnetometer->start_stream();
  // Ten readings at 10 Hz are read in quarters of a second: the observer hears of each part.
  const auto readings = set.magnetometer->read(10, 1.0);
  ASSERT_EQ(readings.size(), 10u);
  EXPECT_GE(notes.readings, 4u);
  EXPECT_EQ(notes.reading->t_s, readings.back().t_s);
  EXPECT_EQ(notes.reading->field_nT, readings.back().field_nT);
}

TEST(InstrumentWatch, PassesAnInstrumentsFailureOnUnchangedAndTellsIt) {
  Notes notes;
  auto set = watched(notes);
  const double limit = set.coil->field_limit_nT();
  try {
    set.coil->set_field({2 * limit, 0.0, 0.0});
    ADD_FAILURE() << "a setpoint beyond the limit was accepted";
  } catch (const instruments::InstrumentError& e) {
    EXPECT_EQ(notes.coil_err, e.what());
  }
  EXPECT_FALSE(notes.setpoint);
}

TEST(InstrumentWatch, NamesTheCoilsFaultsOneByOne) {
  EXPECT_TRUE(coil_fault_names(0).empty());
  const auto bits = static_cast<std::uint16_t>(instruments::CoilFault::watchdog) |
                    static_cast<std::uint16_t>(instruments::CoilFault::interlock_open);
  const auto names = coil_fault_names(bits);
  EXPECT_EQ(names.size(), 2u);
  std::string joined;
  for (const auto& n : names) joined += (joined.empty() ? "" : ", ") + n;
  EXPECT_EQ(joined, instruments::describe_faults(bits));
}

class WatchedRunTest : public RunFixtureTest {};

// A watched run is the run `bench run` makes: the same readings, reading for reading.
TEST_F(WatchedRunTest, IsTheRunUnwatched) {
  auto store = open_store(db_path());
  Notes notes;
  auto run_quick = [&](bool watch) {
    NewRun run;
    run.instruments.seed = 3;
    if (watch) run.instruments.wrap = [&](InstrumentSet& set) { watch_instruments(set, notes); };
    run.db_path = db_path();
    RunHooks hooks;
    hooks.assume_yes = true;
    return run_recipe(store, load_recipe(recipe("quick.json")), run, hooks);
  };
  const RunEnd plain = run_quick(false);
  const RunEnd seen = run_quick(true);
  ASSERT_EQ(plain.status, common::RunStatus::completed);
  ASSERT_EQ(seen.status, common::RunStatus::completed);
  EXPECT_GT(notes.readings, 0u);
  const auto steps = store.steps(plain.run_id);
  ASSERT_EQ(steps.size(), store.steps(seen.run_id).size());
  for (std::size_t i = 0; i < steps.size(); ++i) {
    const auto a = store.samples(plain.run_id, static_cast<int>(i));
    const auto b = store.samples(seen.run_id, static_cast<int>(i));
    ASSERT_EQ(a.size(), b.size()) << "step " << i;
    for (std::size_t k = 0; k < a.size(); ++k) {
      EXPECT_EQ(a[k].t_s, b[k].t_s);
      EXPECT_EQ(a[k].field_nT, b[k].field_nT);
      EXPECT_EQ(a[k].valid, b[k].valid);
    }
  }
}

class IdleMonitorTest : public RunFixtureTest {};

TEST_F(IdleMonitorTest, PollsTheIdleInstrumentsHoldingTheLeaseAndStopGivesItBack) {
  Notes notes;
  std::mutex m;
  std::vector<std::pair<bool, std::string>> told;
  IdleMonitor monitor({Configuration{}, db_path(), 5}, notes,
                      [&](bool watching, const std::string& why_not) {
                        std::lock_guard lock(m);
                        told.emplace_back(watching, why_not);
                      });
  monitor.start();
  const auto deadline = std::chrono::steady_clock::now() + std::chrono::seconds(20);
  auto polled = [&] {
    std::lock_guard lock(notes.mutex);
    return notes.readings >= 2 && notes.status && notes.readback;
  };
  while (!polled() && std::chrono::steady_clock::now() < deadline)
    std::this_thread::sleep_for(std::chrono::milliseconds(20));
  {
    std::lock_guard lock(notes.mutex);
    EXPECT_GE(notes.readings, 2u);
    EXPECT_TRUE(notes.coil_id);
    EXPECT_TRUE(notes.mag_id);
    EXPECT_TRUE(notes.status);
    EXPECT_TRUE(notes.readback);
  }
  // While it watches, nobody else gets the instruments.
  std::string holder;
  EXPECT_FALSE(InstrumentLease::try_take(db_path(), "a run", &holder));
  EXPECT_NE(holder.find("watching"), std::string::npos) << holder;
  monitor.stop();
  EXPECT_TRUE(InstrumentLease::try_take(db_path(), "a run"));
  std::lock_guard lock(m);
  ASSERT_GE(told.size(), 2u);
  EXPECT_EQ(told.front(), std::make_pair(true, std::string()));
  EXPECT_EQ(told.back(), std::make_pair(false, std::string()));
}

TEST_F(IdleMonitorTest, WaitsWhileAnotherProcessHasTheInstruments) {
  const auto held = InstrumentLease::take(db_path(), "running recipe 'quick'");
  Notes notes;
  std::mutex m;
  std::optional<std::pair<bool, std::string>> first;
  IdleMonitor monitor({Configuration{}, db_path(), 5}, notes,
                      [&](bool watching, const std::string& why_not) {
                        std::lock_guard lock(m);
                        if (!first) first.emplace(watching, why_not);
                      });
  monitor.start();
  const auto deadline = std::chrono::steady_clock::now() + std::chrono::seconds(20);
  while (std::chrono::steady_clock::now() < deadline) {
    {
      std::lock_guard lock(m);
      if (first) break;
    }
    std::this_thread::sleep_for(std::chrono::milliseconds(20));
  }
  monitor.stop();
  std::lock_guard lock(m);
  ASSERT_TRUE(first);
  EXPECT_FALSE(first->first);
  EXPECT_NE(first->second.find("running recipe 'quick'"), std::string::npos) << first->second;
  EXPECT_EQ(notes.readings, 0u);
}

}  // namespace
}  // namespace hb::test
