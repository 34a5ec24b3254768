// A certificate's life on the simulated bench: with `station.approval: required` a completed
// calibration's certificate is a draft (no date of issue, DRAFT on every page), `bench approve`
// issues it, a re-analysis of an issued certificate is refused unless it amends it, and an
// amendment gets a number of its own while the certificate it replaces reads superseded, in
// every format.
#include <nlohmann/json.hpp>

#include "e2e_support.hpp"

namespace hb::e2e {
namespace {

using nlohmann::json;

class Approval : public BenchTest {
 protected:
  void SetUp() override {
    BenchTest::SetUp();
    json config = {{"coil", "sim"},
                   {"magnetometer", "sim"},
                   {"power", "coil-relay"},
                   {"station", {{"approval", "required"}, {"lab", {{"name", "Test Lab"}}}}}};
    spit(dir_ / "bench.json", config.dump());
    const auto r = bench("run " + quote(repo("recipes/hmr2300-paper.json")) +
                         " --config bench.json --db bench.db --report-dir r --quiet");
    ASSERT_EQ(r.exit_code, 0) << r.err;
  }

  json certificate(const std::string& number = "") const {
    const auto r = bench("report --run 1 --format json --db bench.db" +
                         (number.empty() ? "" : " --certificate " + quote(number)));
    EXPECT_EQ(r.exit_code, 0) << r.err;
    return json::parse(r.out)["certificate"];
  }

  std::string report(const std::string& format, const std::string& number = "") const {
    const auto r = bench("report --run 1 --format " + format + " --db bench.db --out out." +
                         format + (number.empty() ? "" : " --certificate " + quote(number)));
    EXPECT_EQ(r.exit_code, 0) << r.err;
    if (format != "pdf") return slurp(dir_ / ("out." + format));
    return shell("pdftotext -layout out.pdf -").out;
  }

  // The number of pages of out.pdf and how many of them carry `word`.
  std::pair<int, int> pages_with(const std::string& word) const {
    const std::string info = shell("pdfinfo out.pdf").out;
    const auto at = info.find("Pages:");
    const int pages = at == std::string::npos ? 0 : std::stoi(info.substr(at + 6));
    int with = 0;
    for (int p = 1; p <= pages; ++p) {
      const std::string page = shell(fmt_page(p)).out;
      with += page.find(word) != std::string::npos ? 1 : 0;
    }
    return {pages, with};
  }
  static std::string fmt_page(int p) {
    return "pdftotext -f " + std::to_string(p) + " -l " + std::to_string(p) + " out.pdf -";
  }
};

TEST_F(Approval, ACompletedCalibrationIsADraftWithoutADateOfIssueInEveryFormat) {
  const json c = certificate();
  EXPECT_EQ(c["status"], "draft");
  EXPECT_TRUE(c["issued"].is_null());
  EXPECT_TRUE(c["approved_by"].is_null());
  // The files of the run are the draft's, named so.
  EXPECT_TRUE(std::filesystem::exists(report_of("r", 1, ".pdf"))) << report_of("r", 1, ".pdf");
  EXPECT_NE(report_of("r", 1, ".pdf").string().find("_draft.pdf"), std::string::npos);
  const std::string md = report("md");
  EXPECT_NE(md.find("> **DRAFT: awaiting approval, not issued."), std::string::npos) << md;
  EXPECT_NE(md.find("| Date of issue | not issued \\(draft awaiting approval\\) |"),
            std::string::npos)
      << md;
  const std::string html = report("html");
  EXPECT_NE(html.find("<div class=\"status-mark\" aria-hidden=\"true\">DRAFT</div>"),
            std::string::npos);
  EXPECT_NE(html.find("<p class=\"status\">DRAFT: awaiting approval"), std::string::npos);
  report("pdf");
  const auto [pages, with] = pages_with("DRAFT · not a valid certificate");
  EXPECT_GE(pages, 2);
  EXPECT_EQ(with, pages);
  const auto show = bench("show 1 --db bench.db");
  EXPECT_NE(show.out.find(", draft: awaiting approval"), std::string::npos) << show.out;
}

TEST_F(Approval, ApprovalIssuesTheCertificateWithTheApproversNameAndDate) {
  const std::string number = certificate()["number"];
  const auto r = bench("approve 1 --by 'A. Metrologist' --db bench.db --report-dir r");
  ASSERT_EQ(r.exit_code, 0) << r.err;
  EXPECT_NE(r.out.find("certificate " + number + " issued: approved by A. Metrologist"),
            std::string::npos)
      << r.out;
  const json c = certificate();
  EXPECT_EQ(c["number"], number);
  EXPECT_EQ(c["status"], "issued");
  EXPECT_EQ(c["approved_by"], "A. Metrologist");
  ASSERT_TRUE(c["issued"].is_string());
  EXPECT_EQ(c["approved_at"], c["issued"]);
  const std::string md = report("md");
  EXPECT_EQ(md.find("DRAFT"), std::string::npos);
  EXPECT_NE(
      md.find("| Approved by | A. Metrologist, " + c["issued"].get<std::string>().substr(0, 10)),
      std::string::npos)
      << md;
  report("pdf");
  EXPECT_EQ(pages_with("DRAFT").second, 0);
  // The issued certificate's files beside the draft's.
  EXPECT_TRUE(std::filesystem::exists(report_of("r", 1, ".pdf").parent_path()));
  // Once only; and the approval is in the run's log.
  EXPECT_EQ(bench("approve 1 --by Someone --db bench.db").exit_code, 2);
  const auto show = bench("show 1 --db bench.db");
  EXPECT_NE(show.out.find("approved and issued by A. Metrologist"), std::string::npos);
}

TEST_F(Approval, ADraftFollowsAReanalysisButAnIssuedCertificateIsOnlyAmended) {
  // A draft may be re-analysed freely; an amendment needs an issued certificate.
  EXPECT_EQ(bench("fit 1 --model paper --db bench.db").exit_code, 0);
  EXPECT_EQ(bench("fit 1 --model paper --amend why --db bench.db").exit_code, 2);
  ASSERT_EQ(bench("approve 1 --by A --db bench.db --report-dir r").exit_code, 0);
  const json issued = certificate();
  const auto refused = bench("fit 1 --model paper --db bench.db");
  EXPECT_EQ(refused.exit_code, 2);
  EXPECT_NE(refused.err.find("give --amend REASON"), std::string::npos) << refused.err;
  EXPECT_EQ(certificate(), issued);  // nothing changed, not even a fit row
  // The run's three models, the draft's re-fit (fit 4), and nothing after.
  EXPECT_NE(bench("show 1 --db bench.db").out.find("fit 4"), std::string::npos);
  EXPECT_EQ(bench("show 1 --db bench.db").out.find("fit 5"), std::string::npos);
}

TEST_F(Approval, AnAmendmentReplacesTheIssuedCertificateWhichThenReadsSuperseded) {
  ASSERT_EQ(bench("approve 1 --by A --db bench.db --report-dir r").exit_code, 0);
  const json first = certificate();
  const std::string old_number = first["number"];
  const auto amended = bench(
      "fit 1 --model paper --amend 'coil constant corrected' --by B "
      "--db bench.db --report-dir r");
  ASSERT_EQ(amended.exit_code, 0) << amended.err;
  EXPECT_NE(amended.out.find("replaces certificate " + old_number + " (coil constant corrected)"),
            std::string::npos)
      << amended.out;
  json c = certificate();
  const std::string new_number = c["number"];
  EXPECT_NE(new_number, old_number);
  EXPECT_EQ(c["amends"], old_number);
  EXPECT_EQ(c["amendment_reason"], "coil constant corrected");
  // Under approval the amendment is a draft too; the old one stands until it is approved.
  EXPECT_EQ(c["status"], "draft");
  EXPECT_EQ(certificate(old_number)["status"], "issued");
  ASSERT_EQ(bench("approve 1 --by C --db bench.db --report-dir r").exit_code, 0);
  c = certificate();
  EXPECT_EQ(c["status"], "issued");
  EXPECT_EQ(c["approved_by"], "C");
  const json old = certificate(old_number);
  EXPECT_EQ(old["status"], "superseded");
  EXPECT_EQ(old["superseded_by"], new_number);
  // The superseded certificate states the analysis it was issued on, not the amendment's.
  const auto fit_of = [&](const std::string& number) {
    const auto r = bench("report --run 1 --format json --db bench.db --certificate " + number);
    return json::parse(r.out)["fit"]["id"];
  };
  EXPECT_LT(fit_of(old_number), fit_of(new_number));
  // Every format of each says what it is.
  const std::string md_new = report("md");
  EXPECT_NE(md_new.find("Amended certificate: replaces certificate " + old_number +
                        " \\(coil constant corrected\\)."),
            std::string::npos)
      << md_new;
  const std::string md_old = report("md", old_number);
  EXPECT_NE(md_old.find("SUPERSEDED: replaced by certificate " + new_number), std::string::npos);
  const std::string html_old = report("html", old_number);
  EXPECT_NE(html_old.find(">SUPERSEDED</div>"), std::string::npos);
  report("pdf", old_number);
  const auto [pages, with] = pages_with("SUPERSEDED · not a valid certificate");
  EXPECT_EQ(with, pages);
  const std::string pdf_new = report("pdf");
  EXPECT_NE(pdf_new.find("replaces certificate " + old_number), std::string::npos);
  EXPECT_EQ(pdf_new.find("SUPERSEDED"), std::string::npos);
}

class ApprovalNone : public BenchTest {};

TEST_F(ApprovalNone, WithoutAnApprovalStepTheCertificateIsIssuedWhenTheRunEnds) {
  auto& t = *this;
  ASSERT_EQ(t.bench("run " + quote(repo("recipes/hmr2300-paper.json")) +
                    " --db bench.db --report-dir r --quiet")
                .exit_code,
            0);
  const auto r = t.bench("report --run 1 --format json --db bench.db");
  const json c = json::parse(r.out)["certificate"];
  EXPECT_EQ(c["status"], "issued");
  EXPECT_TRUE(c["issued"].is_string());
  EXPECT_TRUE(c["approved_by"].is_null());
  // An amendment is issued at once and supersedes the first.
  const auto a = t.bench("fit 1 --model paper --amend 'typo in customer' --db bench.db");
  EXPECT_EQ(a.exit_code, 0) << a.err;
  const json now = json::parse(t.bench("report --run 1 --format json --db bench.db").out);
  EXPECT_EQ(now["certificate"]["status"], "issued");
  EXPECT_EQ(now["certificate"]["amends"], c["number"]);
}

}  // namespace
}  // namespace hb::e2e
