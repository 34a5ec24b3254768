// The certificate's life read from the central store: a draft synced, then approved and
// amended on the bench, reads there as the bench reads it after each sync, the superseded
// certificate included.
#include <cmath>
#include <set>

#include <nlohmann/json.hpp>

#include "fleet_support.hpp"

namespace hb::fleet_test {
namespace {

using nlohmann::json;

class FleetQuality : public FleetTest {
 protected:
  json central_certificate(const std::string& number = "") {
    const auto r = bench("report --serial SN-Q --format json --db " + quote(uri_) +
                         (number.empty() ? "" : " --certificate " + quote(number)));
    EXPECT_EQ(r.exit_code, 0) << r.err;
    return json::parse(r.out)["certificate"];
  }
};

TEST_F(FleetQuality, DraftApprovalAndSupersessionReadTheSameFromTheCentralStore) {
  const std::string config = station_config("bench", "cage-q");
  {
    // The approval step lives in the station object.
    json c = json::parse(e2e::slurp(dir_ / config));
    c["station"]["approval"] = "required";
    e2e::spit(dir_ / config, c.dump());
  }
  ASSERT_EQ(calibrate("a.db", "SN-Q", 3, config, quick_calibration()).exit_code, 0);
  ASSERT_EQ(sync("a.db").exit_code, 0);
  json c = central_certificate();
  EXPECT_EQ(c["status"], "draft");
  EXPECT_TRUE(c["issued"].is_null());
  const std::string first = c["number"];

  ASSERT_EQ(bench("approve 1 --by Ada --db a.db --report-dir reports").exit_code, 0);
  ASSERT_EQ(sync("a.db").exit_code, 0);
  c = central_certificate();
  EXPECT_EQ(c["status"], "issued");
  EXPECT_EQ(c["approved_by"], "Ada");
  // Approving is the bench's: the central copy is a copy.
  EXPECT_EQ(bench("approve 1 --by Ada --db " + quote(uri_)).exit_code, 2);

  ASSERT_EQ(
      bench("fit 1 --model paper --amend typo --by Bob --db a.db --report-dir reports").exit_code,
      0);
  ASSERT_EQ(bench("approve 1 --by Cy --db a.db --report-dir reports").exit_code, 0);
  const auto synced = sync("a.db");
  ASSERT_EQ(synced.exit_code, 0) << synced.err;
  c = central_certificate();
  EXPECT_NE(c["number"], first);
  EXPECT_EQ(c["amends"], first);
  EXPECT_EQ(c["status"], "issued");
  const json old = central_certificate(first);
  EXPECT_EQ(old["status"], "superseded");
  EXPECT_EQ(old["superseded_by"], c["number"]);
  const auto md = bench("report --serial SN-Q --format md --certificate " + quote(first) +
                        " --db " + quote(uri_));
  EXPECT_NE(md.out.find("SUPERSEDED: replaced by certificate " + c["number"].get<std::string>()),
            std::string::npos)
      << md.out;
}

// A travelling check sensor measured on two benches synced to one central store. Bench B's
// x coil makes 0.5 % more field than its constant says: the sensor's x output then reads 0.5 %
// more per commanded nT there, which on the simulated bench is the sensor's first column of A
// scaled by 1.005 (what the fit of a biased bench sees). Only scale_x may disagree.
TEST_F(FleetQuality, EnNumbersFlagTheParameterABiasedCoilConstantMoves) {
  const std::vector<std::vector<double>> A = {
      {0.9599, -0.0209, -0.0065}, {0.0020, 0.9476, -0.0040}, {0.0011, 0.0561, 0.9657}};
  auto bench_config = [&](const std::string& id, double x_gain) {
    auto a = A;
    for (auto& row : a) row[0] *= x_gain;
    json c = {{"station", {{"id", id}}}, {"sim", {{"sensor", {{"serial", "TRAVEL-1"}, {"A", a}}}}}};
    e2e::spit(dir_ / (id + ".json"), c.dump());
    return id + ".json";
  };
  const std::string cal = quick_calibration();
  ASSERT_EQ(calibrate("a.db", "TRAVEL-1", 11, bench_config("cage-a", 1.0), cal).exit_code, 0);
  ASSERT_EQ(calibrate("b.db", "TRAVEL-1", 12, bench_config("cage-b", 1.005), cal).exit_code, 0);
  ASSERT_EQ(sync("a.db").exit_code, 0);
  ASSERT_EQ(sync("b.db").exit_code, 0);
  const auto r = bench("compare --serial TRAVEL-1 --format json --db " + quote(uri_));
  EXPECT_EQ(r.exit_code, 1) << r.err;  // a disagreement is a failed comparison
  const json j = json::parse(r.out);
  ASSERT_EQ(j["benches"].size(), 2u) << j.dump(2);
  std::set<std::string> flagged;
  double en_scale_x = 0;
  for (const auto& e : j["en"]) {
    if (e["flagged"]) flagged.insert(e["parameter"]);
    if (e["parameter"] == "scale_x") en_scale_x = e["En"];
  }
  EXPECT_EQ(flagged, std::set<std::string>{"scale_x"}) << j.dump(2);
  EXPECT_GT(std::abs(en_scale_x), 1.0);
  const auto text = bench("compare --serial TRAVEL-1 --db " + quote(uri_));
  EXPECT_NE(text.out.find("1 of "), std::string::npos) << text.out;
  // One bench alone has nothing to compare, and agrees with itself.
  const auto alone = bench("compare --serial TRAVEL-1 --db a.db");
  EXPECT_EQ(alone.exit_code, 0);
  EXPECT_NE(alone.out.find("nothing to compare"), std::string::npos) << alone.out;
}

}  // namespace
}  // namespace hb::fleet_test
