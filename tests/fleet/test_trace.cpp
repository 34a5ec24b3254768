// `bench trace` on the fleet's central store lists what the bench's own database lists: the
// coil calibration made with a reference certificate and the sensor's certificate made through
// that coil calibration, from the runs synced there.
#include <gtest/gtest.h>

#include <nlohmann/json.hpp>

#include "fleet_support.hpp"

namespace hb::fleet_test {
namespace {

using nlohmann::json;

class FleetTrace : public FleetTest {};

// Every row but the run id, which each store numbers itself.
json without_run_ids(json rows) {
  for (auto& r : rows) r.erase("run");
  return rows;
}

TEST_F(FleetTrace, TheCentralStoreListsWhatTheBenchListsForEitherStandard) {
  const std::string cage = R"("coil": "sim-supplies", "magnetometer": "sim",
      "reference_magnetometer": "sim")";
  const std::string reference = R"("reference_magnetometer": {"certificate": "REF-FLEET-1",
      "U_nT": 2.5, "due": "2099-01-01"})";
  e2e::spit(dir_ / "cage.json",
            "{" + cage + R"(, "station": {"id": "cage-7", )" + reference + "}}");
  auto r = bench("run " + quote(repo("recipes/coil-system.json")) +
                 " --config cage.json --db a.db --report-dir reports");
  ASSERT_EQ(r.exit_code, 0) << r.err;
  const auto coils = json::parse(bench("trace REF-FLEET-1 --db a.db --json").out);
  ASSERT_EQ(coils.size(), 1u) << coils.dump();
  const std::string number = coils[0]["certificate"];

  e2e::spit(dir_ / "dut.json", "{" + cage +
                                   R"(, "station": {"id": "cage-7", "coil_calibration": ")" +
                                   number + R"(", )" + reference + "}}");
  r = calibrate("a.db", "SN-T1", 5, "dut.json", quick_calibration());
  ASSERT_EQ(r.exit_code, 0) << r.err;
  ASSERT_EQ(sync("a.db").exit_code, 0);

  for (const std::string& standard : {std::string("REF-FLEET-1"), number}) {
    const auto bench_rows = bench("trace " + standard + " --db a.db --json");
    const auto central_rows = bench("trace " + standard + " --db " + quote(uri_) + " --json");
    ASSERT_EQ(central_rows.exit_code, 0) << central_rows.err;
    const json b = json::parse(bench_rows.out), c = json::parse(central_rows.out);
    EXPECT_EQ(b.size(), standard == number ? 1u : 2u) << b.dump();
    EXPECT_EQ(without_run_ids(c), without_run_ids(b)) << standard;
  }
  const json sensor =
      json::parse(bench("trace " + number + " --db " + quote(uri_) + " --json").out);
  ASSERT_EQ(sensor.size(), 1u);
  EXPECT_EQ(sensor[0]["serial"], "SN-T1");
  EXPECT_EQ(sensor[0]["via"], number);
}

}  // namespace
}  // namespace hb::fleet_test
