#pragma once
// The bench library's tests: a real store in a temporary folder, and a simulated run made
// through the library itself (no `bench` process).
#include <gtest/gtest.h>

#include <string>

#include "db_fixture.hpp"
#include "hb/bench/session.hpp"

namespace hb::bench::test {

class BenchLibraryTest : public ::testing::Test {
 protected:
  std::string db_path() const { return dir_.file("bench.db"); }
  static std::string recipe(const std::string& name) {
    return std::string(HB_SOURCE_DIR) + "/recipes/" + name;
  }

  // Runs a shipped recipe on the in-process simulated bench, silently, without reports.
  RunEnd run(db::Store& store, const std::string& recipe_name, std::uint64_t seed = 1,
             const std::string& serial = "") {
    NewRun run;
    run.instruments.seed = seed;
    if (!serial.empty()) run.serial = serial;
    run.db_path = db_path();
    RunHooks hooks;
    hooks.assume_yes = true;
    return run_recipe(store, load_recipe(recipe(recipe_name)), run, hooks);
  }

  db::test::TempDir dir_;
};

}  // namespace hb::bench::test
