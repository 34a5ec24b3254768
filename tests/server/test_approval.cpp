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

}  // namespace
}  // namespace hb::server_test
