// The report model and its renderers: one typed model, every format from it, every string
// from the run escaped.
#include <chrono>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <stdexcept>

#include "hb/app/report_files.hpp"
#include "hb/common/errors.hpp"
#include "hb/report/formats.hpp"
#include "hb/report/render_thread.hpp"
#include "hb/report/report.hpp"
#include "readable_text.hpp"
#include "run_fixture.hpp"

namespace hb::test {
namespace {

// A file's bytes; a PDF's creation time, to the second, left out.
std::string file_bytes(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  std::stringstream bytes;
  bytes << in.rdbuf();
  std::string s = bytes.str();
  if (const auto at = s.find("/CreationDate ("); at != std::string::npos)
    s.erase(at, s.find(')', at) - at);
  return s;
}

class ReportTest : public RunFixtureTest {
 protected:
  void SetUp() override { store_.emplace(open_store(db_path())); }
  std::optional<db::Store> store_;
};

TEST_F(ReportTest, TheModelCarriesTheRunTheFitAndTheValidation) {
  const auto end = run(*store_, quick_calibration());
  const Report r = build_report(*store_, end.run_id, "");
  EXPECT_EQ(r.serial, "SIM-0001");
  EXPECT_EQ(r.model, "paper") << "the primary model by default";
  EXPECT_EQ(r.run.recipe, "quick");
  EXPECT_STREQ(common::to_string(r.run.status), "completed");
  ASSERT_TRUE(r.validation);
  EXPECT_EQ(r.validation->vectors.size(), 2u);
  EXPECT_EQ(r.comparison.size(), 2u);
  EXPECT_EQ(r.history.size(), 1u);
  EXPECT_EQ(r.parameters.session_means_nT.size(), 2u);
  EXPECT_TRUE(r.parameters.b_ij_nT);
  EXPECT_EQ(build_report(*store_, end.run_id, "paper-no-b").model, "paper-no-b");
  EXPECT_THROW(build_report(*store_, end.run_id, "affine"), NotFoundError);
  EXPECT_THROW(build_report(*store_, 99, ""), NotFoundError);
}

TEST_F(ReportTest, TheJsonDocumentIsTheModelAndReadsBackTheSame) {
  const auto end = run(*store_, "quick.json");
  const Report r = build_report(*store_, end.run_id, "");
  const auto doc = render_json(r);
  EXPECT_EQ(doc.at("format"), "helmholtz-bench/calibration@1");
  EXPECT_EQ(doc.at("serial"), "SIM-0001");
  EXPECT_EQ(doc.at("run").at("id"), end.run_id);
  const FitSummary back = FitSummary::from_json(doc, "doc");
  EXPECT_EQ(back.A, r.parameters.A);
  EXPECT_EQ(back.B0_sigma_nT, r.parameters.B0_sigma_nT);
  EXPECT_EQ(*back.b_ij_nT, *r.parameters.b_ij_nT);
  EXPECT_EQ(doc.at("validation").at("vectors").size(), 2u);
  EXPECT_EQ(doc.at("steps").size(), r.steps.size());
}

TEST_F(ReportTest, EveryFormatShowsTheVerdictAndTheTable) {
  const auto end = run(*store_, "quick.json");
  const Report r = build_report(*store_, end.run_id, "");
  const std::string text = render_text(r), md = render_markdown(r), html = render_html(r);
  EXPECT_NE(text.find("Validation (Table 1), limit 50.0 nT per axis"), std::string::npos) << text;
  EXPECT_NE(md.find("**Result: PASS**"), std::string::npos) << md;
  EXPECT_NE(md.find("## Validation (paper Table 1)"), std::string::npos);
  EXPECT_NE(html.find("data:image/svg+xml;base64,"), std::string::npos);
  EXPECT_NE(html.find("class=\"pass\">PASS"), std::string::npos);
  EXPECT_EQ(html.rfind("</html>\n"), html.size() - 8);
}

TEST_F(ReportTest, StringsFromTheRunAreTextNeverMarkup) {
  const auto end = run(*store_, "quick.json", 1, "<script>x</script>|*");
  const Report r = build_report(*store_, end.run_id, "");
  const std::string md = render_markdown(r), html = render_html(r);
  EXPECT_EQ(html.find("<script>"), std::string::npos);
  EXPECT_NE(html.find("&lt;script&gt;x&lt;/script&gt;"), std::string::npos);
  EXPECT_EQ(md.find("<script>"), std::string::npos);
  EXPECT_NE(md.find("&lt;script&gt;x&lt;/script&gt;\\|\\*"), std::string::npos) << md;
}

TEST_F(ReportTest, ReportFilesGoUnderTheSerialsFolder) {
  const auto end = run(*store_, "quick.json");
  const std::string base =
      write_report_files(build_report(*store_, end.run_id, ""), dir_.file("reports"));
  for (const char* ext : {".json", ".md", ".html"})
    EXPECT_TRUE(std::filesystem::exists(base + ext)) << base << ext;
  EXPECT_NE(base.find("SIM-0001"), std::string::npos);
}

// The PDF laid out on a thread of its own is the PDF this thread lays out, byte for byte, and
// the files written with one are the files written without: the HTML's figures too, though
// the other thread draws at the same time and this one has drawn the same figures before.
TEST_F(ReportTest, ARenderThreadWritesTheSameFilesAsThisThread) {
  const auto end = run(*store_, quick_calibration());
  const Report r = build_report(*store_, end.run_id, "");
  const Format& pdf = *find_format("pdf");
  RenderThread ahead(pdf);
  const std::string base = write_report_files(r, dir_.file("with"), &ahead);
  const std::string plain = write_report_files(r, dir_.file("without"));
  for (const auto& format : formats()) {
    const std::string ext = "." + std::string(format.extension);
    EXPECT_EQ(file_bytes(base + ext), file_bytes(plain + ext)) << ext;
  }
  EXPECT_EQ(file_bytes(base + ".pdf").rfind("%PDF-", 0), 0u);
}

std::string refuse(const Report&) { throw InputError("no room for this page"); }

// What a render on the other thread throws reaches the caller as it was; a thread that was
// never asked ends with its owner; and it renders one report only.
TEST_F(ReportTest, ARenderThreadPassesItsErrorOnAndEndsWhenNotAsked) {
  const Report r;
  const Format failing{"x", "x", "text/plain", false, &refuse};
  {
    RenderThread ahead(failing);
    auto result = ahead.render(r);
    EXPECT_THROW(
        {
          try {
            result.get();
          } catch (const InputError& e) {
            EXPECT_STREQ(e.what(), "no room for this page");
            throw;
          }
        },
        InputError);
    EXPECT_THROW(ahead.render(r), std::logic_error);
  }
  { RenderThread idle(*find_format("pdf")); }
}

TEST_F(ReportTest, TheHistoryIsTheSerialsCompletedCalibrationsOldestFirst) {
  const std::string calibration = quick_calibration();
  run(*store_, calibration, 1);
  run(*store_, "quick.json", 2);  // a check: measured, never part of the history
  run(*store_, calibration, 3);
  const auto last = run(*store_, calibration, 4);
  const Report r = build_report(*store_, last.run_id, "");
  ASSERT_EQ(r.history.size(), 3u);
  EXPECT_EQ(r.history[0].run, 1);
  EXPECT_EQ(r.history[1].run, 3);
  EXPECT_EQ(r.history.back().run, last.run_id);
  EXPECT_FALSE(r.history[0].drift_in_U);
  ASSERT_TRUE(r.history[1].drift_in_U);
  // Two calibrations of one simulated sensor differ by their noise: a drift of the order of
  // one combined uncertainty, not many.
  EXPECT_LT(r.history[1].drift_in_U->A.cwiseAbs().maxCoeff(), 5.0);
}

TEST_F(ReportTest, TheHistoryHasAFixedLength) {
  const std::string calibration = quick_calibration();
  for (std::uint64_t seed = 1; seed <= kHistoryLength + 3; ++seed) run(*store_, calibration, seed);
  const auto r = build_report(*store_, kHistoryLength + 3, "");
  ASSERT_EQ(r.history.size(), kHistoryLength);
  EXPECT_EQ(r.history.front().run, 4);
  EXPECT_EQ(r.history.back().run, static_cast<int64_t>(kHistoryLength) + 3);
}

TEST_F(ReportTest, ACompletedCalibrationHasACertificateACheckHasNone) {
  const auto check = run(*store_, "quick.json");
  RunHooks hooks;
  EXPECT_FALSE(publish(*store_, check.run_id, "", hooks));
  EXPECT_FALSE(build_report(*store_, check.run_id, "").certificate);
  const auto cal = run(*store_, quick_calibration());
  publish(*store_, cal.run_id, "", hooks);
  const auto r = build_report(*store_, cal.run_id, "");
  ASSERT_TRUE(r.certificate);
  // The simulated bench's series, under the id this unnamed bench generated.
  EXPECT_EQ(r.certificate->number.rfind("SIM-" + store_->station_id() + "-20", 0), 0u)
      << r.certificate->number;
  // Issued once: publishing again keeps the number.
  publish(*store_, cal.run_id, "", hooks);
  EXPECT_EQ(build_report(*store_, cal.run_id, "").certificate->number, r.certificate->number);
  const auto json = render_json(r);
  EXPECT_EQ(json.at("certificate").at("number"), r.certificate->number);
  EXPECT_EQ(json.at("certificate").at("item").at("serial"), "SIM-0001");
}

// A certificate recommends a recalibration only where the lab and its customer agreed on an
// interval (ISO/IEC 17025, 7.8.4.3): with `station.recalibration_interval_days`, and then on
// every format, that many days after the calibration date.
TEST_F(ReportTest, ACertificateGivesARecalibrationDateOnlyWhenTheStationSetsAnInterval) {
  RunHooks hooks;
  hooks.assume_yes = true;
  NewRun plain;
  plain.db_path = db_path();
  const auto a = run_recipe(*store_, load_recipe(quick_calibration()), plain, hooks);
  publish(*store_, a.run_id, "", hooks);
  const Report ra = build_report(*store_, a.run_id, "");
  ASSERT_TRUE(ra.certificate);
  EXPECT_EQ(ra.certificate->recalibration_date, "");
  EXPECT_TRUE(render_json(ra).at("certificate").at("recalibration_date").is_null());
  for (const auto& [format, text] : readable_text(ra, dir_.file("plain")))
    if (format != "json") {  // whose recalibration_date is null, checked above
      EXPECT_EQ(text.find("ecalibration"), std::string::npos) << format << ":\n" << text;
    }

  NewRun agreed = plain;
  agreed.config.station.recalibration_interval_days = 730;
  const auto b = run_recipe(*store_, load_recipe(quick_calibration()), agreed, hooks);
  publish(*store_, b.run_id, "", hooks);
  const Report rb = build_report(*store_, b.run_id, "");
  ASSERT_TRUE(rb.certificate);
  // The calibration date plus 730 days, by the calendar.
  const std::string cal = rb.certificate->calibration_date;
  const std::chrono::year_month_day day{std::chrono::year(std::stoi(cal.substr(0, 4))),
                                        std::chrono::month(std::stoul(cal.substr(5, 2))),
                                        std::chrono::day(std::stoul(cal.substr(8, 2)))};
  const std::chrono::year_month_day due{std::chrono::sys_days(day) + std::chrono::days(730)};
  char due_text[16];
  std::snprintf(due_text, sizeof due_text, "%04d-%02u-%02u", static_cast<int>(due.year()),
                static_cast<unsigned>(due.month()), static_cast<unsigned>(due.day()));
  const std::string expected = due_text;
  EXPECT_EQ(rb.certificate->recalibration_date, expected);
  EXPECT_EQ(render_json(rb).at("certificate").at("recalibration_date"), expected);
  for (const auto& [format, text] : readable_text(rb, dir_.file("agreed")))
    EXPECT_NE(text.find(expected), std::string::npos) << format << ":\n" << text;
}

// The certificate's rows are in words: no name of the code (a rename once turned the
// "Station" row into "StationProfile" on every PDF and HTML page).
TEST_F(ReportTest, TheCertificatesRowsSayStationNotTheCodesName) {
  const auto end = run(*store_, quick_calibration());
  RunHooks hooks;
  publish(*store_, end.run_id, "", hooks);
  const Report r = build_report(*store_, end.run_id, "");
  for (const auto& [format, text] : readable_text(r, dir_.file("rows"))) {
    EXPECT_EQ(text.find("StationProfile"), std::string::npos) << format;
    if (format == "pdf") {  // the HTML has the row only for a named station
      EXPECT_NE(text.find("Station"), std::string::npos) << format;
    }
  }
}

}  // namespace
}  // namespace hb::test
