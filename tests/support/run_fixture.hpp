#pragma once
// The application and analysis tests: a real store in a temporary folder, and a simulated run made
// through the library itself (no `bench` process).
#include <gtest/gtest.h>

#include <fstream>
#include <sstream>
#include <string>

#include "db_fixture.hpp"
#include "hb/app/session.hpp"
#include "hb/report/report.hpp"

namespace hb::test {

using namespace hb::analysis;
using namespace hb::report;
using namespace hb::app;
using namespace hb::common;

class RunFixtureTest : public ::testing::Test {
 protected:
  std::string db_path() const { return dir_.file("bench.db"); }
  static std::string recipe(const std::string& name) {
    return std::string(HB_SOURCE_DIR) + "/recipes/" + name;
  }

  // quick.json as a calibration rather than a check: a copy in the test folder.
  std::string quick_calibration() const {
    std::ifstream in(recipe("quick.json"));
    std::stringstream text;
    text << in.rdbuf();
    std::string s = text.str();
    s.replace(s.find("\"purpose\": \"check\""), 18, "\"purpose\": \"calibration\"");
    const std::string path = dir_.file("quick-calibration.json");
    std::ofstream(path) << s;
    return path;
  }

  // Runs a shipped recipe (or a recipe file given by its path) on the in-process simulated
  // bench, silently, without reports.
  RunEnd run(db::Store& store, const std::string& recipe_name, std::uint64_t seed = 1,
             const std::string& serial = "") {
    NewRun run;
    run.instruments.seed = seed;
    if (!serial.empty()) run.serial = serial;
    run.db_path = db_path();
    RunHooks hooks;
    hooks.assume_yes = true;
    const std::string path =
        recipe_name.find('/') == std::string::npos ? recipe(recipe_name) : recipe_name;
    return run_recipe(store, load_recipe(path), run, hooks);
  }

  db::test::TempDir dir_;
};

}  // namespace hb::test
