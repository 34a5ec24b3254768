// The certificate's life read from the central store: a draft synced, then approved and
// amended on the bench, reads there as the bench reads it after each sync, the superseded
// certificate included.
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

}  // namespace
}  // namespace hb::fleet_test
