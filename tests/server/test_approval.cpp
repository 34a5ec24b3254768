// Approval at the station: the token file names people with a role each, only an approver's
// token approves a draft certificate (an operator's, or the single token of an older file,
// gets 403), and the approval issues it as `bench approve` does.
#include "station_support.hpp"

namespace hb::server_test {
namespace {

bool mentions(const std::string& s, const std::string& part) {
  return s.find(part) != std::string::npos;
}

class StationApproval : public StationTest {
 protected:
  // A completed calibration whose certificate is a draft, made by `bench run`.
  void draft_run() {
    spit(dir_ / "bench.json", R"({"station": {"approval": "required"}})");
    const std::string cmd = "cd '" + dir_.string() + "' && '" + HB_BENCH_EXE + "' run '" +
                            repo("recipes/hmr2300-paper.json") +
                            "' --config bench.json --db bench.db --report-dir reports --quiet "
                            ">/dev/null 2>&1";
    ASSERT_EQ(std::system(cmd.c_str()), 0);
  }
};

TEST_F(StationApproval, OnlyAnApproversTokenApprovesAndTheCertificateIsIssued) {
  draft_run();
  spit(dir_ / "users.token",
       "# token role name\n"
       "0123456789abcdef0123 operator Tom Operator\n"
       "fedcba9876543210fedc approver Ada Approver\n");
  serve({"--token-file", "users.token"});
  token_ = "0123456789abcdef0123";
  EXPECT_EQ(get("/api/runs/1").j()["certificate_status"], "draft");
  const auto by_operator = post("/api/runs/1/approve", json::object());
  EXPECT_REFUSED(by_operator, 403);
  EXPECT_TRUE(mentions(by_operator.body, "Tom Operator is an operator")) << by_operator.body;
  token_ = "not-a-token-of-this-station";
  EXPECT_REFUSED(post("/api/runs/1/approve", json::object()), 401);
  token_ = "fedcba9876543210fedc";
  const auto approved = post("/api/runs/1/approve", json::object());
  ASSERT_EQ(approved.status, 200u) << approved.body;
  EXPECT_EQ(approved.j()["status"], "issued");
  EXPECT_EQ(approved.j()["approved_by"], "Ada Approver");
  EXPECT_EQ(get("/api/runs/1").j()["certificate_status"], "issued");
  const auto doc = json::parse(get("/api/runs/1/report.json").body);
  EXPECT_EQ(doc["certificate"]["approved_by"], "Ada Approver");
  // Issued once: a second approval is refused.
  EXPECT_REFUSED(post("/api/runs/1/approve", json::object()), 400);
}

TEST_F(StationApproval, AFileOfOneTokenStillServesButApprovesNothing) {
  draft_run();
  spit(dir_ / "station.token", "0123456789abcdef0123456789abcdef\n");
  serve({"--token-file", "station.token"});
  token_ = "0123456789abcdef0123456789abcdef";
  EXPECT_EQ(get("/api/status").status, 200u);
  EXPECT_EQ(get("/api/runs/1").status, 200u);
  const auto refused = post("/api/runs/1/approve", json::object());
  EXPECT_REFUSED(refused, 403);
  EXPECT_EQ(get("/api/runs/1").j()["certificate_status"], "draft");
}

// The quality card's API: the draft is listed until it is approved; a check standard never
// run is said to be; its chart is SVG, and a serial with no run has none.
TEST_F(StationApproval, TheQualityStateListsDraftsAndTheCheckStandards) {
  draft_run();
  spit(dir_ / "station.json", R"({"station": {"check_standards": ["CHK-9"]}})");
  spit(dir_ / "users.token", "fedcba9876543210fedc approver Ada Approver\n");
  serve({"--token-file", "users.token", "--config", "station.json"});
  token_ = "fedcba9876543210fedc";
  json q = get("/api/quality").j();
  ASSERT_EQ(q["drafts"].size(), 1u) << q.dump();
  EXPECT_EQ(q["drafts"][0]["run"], 1);
  EXPECT_TRUE(q["gate"]["open"]);
  EXPECT_EQ(q["gate"]["never_run"], json::array({"CHK-9"}));
  EXPECT_TRUE(q["check_standards"][0]["in_control"].is_null());
  // The calibrated sensor's own chart, though it is no check standard: one run, no limits.
  const auto svg = get("/api/quality/chart.svg?serial=SIM-0001&param=B0_x_nT");
  ASSERT_EQ(svg.status, 200u) << svg.body;
  EXPECT_EQ(svg.header("content-type"), "image/svg+xml");
  EXPECT_TRUE(mentions(svg.body, "<svg"));
  EXPECT_REFUSED(get("/api/quality/chart.svg?serial=CHK-9"), 404);
  EXPECT_REFUSED(get("/api/quality/chart.svg?serial=SIM-0001&param=nope"), 400);
  ASSERT_EQ(post("/api/runs/1/approve", json::object()).status, 200u);
  q = get("/api/quality").j();
  EXPECT_TRUE(q["drafts"].empty()) << q.dump();
}

}  // namespace
}  // namespace hb::server_test
