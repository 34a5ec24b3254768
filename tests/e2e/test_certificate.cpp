// What a customer receives for a serial: reports that tell the truth and never overwrite one
// another, the certificate of the serial's calibration (not of a later check), exports a
// spreadsheet or Python reads, and corrections of what a spreadsheet writes.
#include <algorithm>
#include <set>

#include "e2e_support.hpp"
#include "test_resume_support.hpp"

namespace hb::e2e {
namespace {

using nlohmann::json;

class Certificate : public BenchTest {
 protected:
  // quick.json as a calibration of its own: 38 s of lab time, a certificate at the end.
  std::string quick_calibration() {
    std::string text = slurp(repo("recipes/quick.json"));
    text.replace(text.find("\"purpose\": \"check\""), 18, "\"purpose\": \"calibration\"");
    text.replace(text.find("\"recipe\": \"quick\""), 17, "\"recipe\": \"quick-cal\"");
    spit(dir_ / "quick-cal.json", text);
    return "quick-cal.json";
  }
};

TEST_F(Certificate, ReportFilesSayWhatTheStoreSaysOnceTheRunHasEnded) {
  const auto r =
      bench("run " + quick_calibration() + " --db bench.db --quiet --operator 'A. Tech'");
  ASSERT_EQ(r.exit_code, 0) << r.err;
  const auto doc = json::parse(slurp(report_of("reports", 1)));
  EXPECT_EQ(doc.at("run").at("status"), "completed");
  EXPECT_TRUE(doc.at("run").at("ended").is_string());
  Query q(dir_ / "bench.db");
  EXPECT_EQ(doc.at("run").at("ended"), q.text("SELECT ended_at FROM runs WHERE id = 1"));
  EXPECT_NE(slurp(report_of("reports", 1, ".md")).find("status completed"), std::string::npos);
  EXPECT_NE(slurp(report_of("reports", 1, ".html")).find("status completed"), std::string::npos);
  // Named by serial, UTC date and the run's short UUID.
  const std::string uuid = q.text("SELECT uuid FROM runs WHERE id = 1");
  const std::string name = report_of("reports", 1).filename().string();
  const std::string prefix = "SIM-0001_20", suffix = "_" + uuid.substr(0, 8) + ".json";
  ASSERT_EQ(name.size(), prefix.size() + 6 + suffix.size()) << name;
  EXPECT_EQ(name.substr(0, prefix.size()), prefix) << name;
  EXPECT_EQ(name.substr(prefix.size(), 6).find_first_not_of("0123456789"), std::string::npos)
      << name;
  EXPECT_EQ(name.substr(prefix.size() + 6), suffix) << name;
  for (const char* ext : {".md", ".html", ".pdf"})
    EXPECT_TRUE(std::filesystem::exists(report_of("reports", 1, ext))) << ext;
}

TEST_F(Certificate, RunsOfTwoDatabasesNeverOverwriteEachOthersReports) {
  const std::string recipe = quick_calibration();
  ASSERT_EQ(bench("run " + recipe + " --db a.db --quiet --seed 1").exit_code, 0);
  ASSERT_EQ(bench("run " + recipe + " --db b.db --quiet --seed 2").exit_code, 0);
  std::size_t json_files = 0;
  for (const auto& e : std::filesystem::directory_iterator(dir_ / "reports/SIM-0001"))
    json_files += e.path().extension() == ".json";
  EXPECT_EQ(json_files, 2u) << "run 1 of each database has its own report";
}

TEST_F(Certificate, AnUnwritableReportFolderIsRefusedBeforeAnythingMoves) {
  spit(dir_ / "not-a-folder", "a file");
  const auto r = bench("run " + quick_calibration() +
                       " --db bench.db --quiet --report-dir not-a-folder/reports");
  EXPECT_EQ(r.exit_code, 2);
  EXPECT_NE(r.err.find("--report-dir not-a-folder/reports"), std::string::npos) << r.err;
  EXPECT_FALSE(std::filesystem::exists(dir_ / "bench.db")) << "nothing stored, nothing moved";
}

TEST_F(Certificate, AReportThatFailsLeavesTheRunCompletedAndCanBeWrittenAgain) {
  // The serial's folder is taken by a file: the check of the report folder passes, the
  // report itself cannot be written.
  spit(dir_ / "reports/SIM-0001", "in the way");
  const auto r = bench("run " + quick_calibration() + " --db bench.db --quiet");
  EXPECT_EQ(r.exit_code, 0) << "the calibration passed: " << r.err;
  EXPECT_NE(r.err.find("the report could not be written"), std::string::npos) << r.err;
  Query q(dir_ / "bench.db");
  EXPECT_EQ(q.text("SELECT status FROM runs WHERE id = 1"), "completed");
  EXPECT_EQ(q.text("SELECT count(*) FROM events WHERE kind = 'report_failed'"), "1");
  // A later command does not take the run for interrupted.
  EXPECT_EQ(bench("runs --db bench.db").err.find("interrupted"), std::string::npos);
  const auto again = bench("report --run 1 --db bench.db --format pdf --out again.pdf");
  EXPECT_EQ(again.exit_code, 0) << again.err;
  EXPECT_EQ(slurp(dir_ / "again.pdf").rfind("%PDF-", 0), 0u);
}

TEST_F(Certificate, TheSerialsReportIsItsLatestCalibrationNotALaterCheck) {
  ASSERT_EQ(bench("run " + quick_calibration() + " --db bench.db --quiet").exit_code, 0);
  ASSERT_EQ(bench("run " + quote(repo("recipes/quick.json")) + " --db bench.db --quiet").exit_code,
            0);
  const auto serial =
      json::parse(bench("report --serial SIM-0001 --db bench.db --format json").out);
  EXPECT_EQ(serial.at("run").at("id"), 1) << "run 2 is a check";
  EXPECT_EQ(serial.at("history").size(), 1u) << "a check is no calibration of the history";
  EXPECT_TRUE(serial.contains("certificate"));
  const auto check =
      json::parse(bench("report --serial SIM-0001 --recipe quick --db bench.db --format json").out);
  EXPECT_EQ(check.at("run").at("id"), 2);
  EXPECT_FALSE(check.contains("certificate")) << "a check earns no certificate";
  EXPECT_EQ(json::parse(bench("report --run 2 --db bench.db --format json").out).at("run").at("id"),
            2);
  const auto none = bench("report --serial NOPE --db bench.db");
  EXPECT_EQ(none.exit_code, 2);
  EXPECT_NE(none.err.find("serial NOPE: no run"), std::string::npos) << none.err;
}

TEST_F(Certificate, CertificateNumbersAreNeverGivenTwice) {
  const std::string recipe = quick_calibration();
  for (int seed = 1; seed <= 3; ++seed)
    ASSERT_EQ(
        bench("run " + recipe + " --db bench.db --quiet --seed " + std::to_string(seed)).exit_code,
        0);
  Query q(dir_ / "bench.db");
  const auto rows = q.rows("SELECT number FROM certificates ORDER BY sequence");
  ASSERT_EQ(rows.size(), 3u);
  EXPECT_LT(rows[0][0], rows[1][0]);
  EXPECT_LT(rows[1][0], rows[2][0]);
  // A deleted run's number is not reused: its series counts on.
  q.rows("PRAGMA foreign_keys = ON");
  q.rows("DELETE FROM runs WHERE id = 3");
  ASSERT_EQ(bench("run " + recipe + " --db bench.db --quiet --seed 4").exit_code, 0);
  EXPECT_EQ(q.text("SELECT max(sequence) FROM certificates"), "4");
  const std::string fourth =
      q.text("SELECT number FROM certificates ORDER BY sequence DESC LIMIT 1");
  EXPECT_EQ(fourth.substr(fourth.size() - 7), "-000004") << fourth;
}

TEST_F(Certificate, TwoDatabasesOfOneStationOrTwoUnnamedBenchesNeverGiveOneNumber) {
  const std::string recipe = quick_calibration();
  spit(dir_ / "cage7.json", R"({"station": {"id": "CAGE7"}})");
  for (const char* db : {"a.db", "b.db"})
    ASSERT_EQ(bench("run " + recipe + " --db " + db + " --quiet --config cage7.json").exit_code, 0);
  for (const char* db : {"c.db", "d.db"})
    ASSERT_EQ(bench("run " + recipe + " --db " + db + " --quiet").exit_code, 0);
  std::set<std::string> numbers;
  for (const char* db : {"a.db", "b.db", "c.db", "d.db"}) {
    Query q(dir_ / db);
    const std::string number = q.text("SELECT number FROM certificates");
    numbers.insert(number);
    // Station CAGE7 numbers carry each file's book; an unnamed bench its generated id.
    const std::string station = q.text("SELECT value FROM station WHERE key = 'id'");
    const std::string book = q.text("SELECT value FROM station WHERE key = 'book'");
    if (station == "CAGE7")
      EXPECT_NE(number.find("-" + book + "-"), std::string::npos) << number;
    else
      EXPECT_EQ(number.rfind("SIM-" + station + "-20", 0), 0u) << number;
  }
  EXPECT_EQ(numbers.size(), 4u);
}

// A calibration's run ends with its verdict, its certificate and its PDF; `bench show` says
// both, and the listing keeps to 100 columns with a long serial and a long recipe name.
TEST_F(Certificate, TheVerdictAndTheCertificateAreWhereATechnicianLooks) {
  std::string text = slurp(dir_ / quick_calibration());
  text.replace(text.find("\"recipe\": \"quick-cal\""), 21,
               "\"recipe\": \"quick-calibration-of-the-long-name\"");
  spit(dir_ / "long.json", text);
  const auto r = bench("run long.json --db bench.db --yes --serial MAG-SERIAL-0123456789-XYZ");
  ASSERT_EQ(r.exit_code, 0) << r.err;
  Query q(dir_ / "bench.db");
  const std::string number = q.text("SELECT number FROM certificates WHERE run_id = 1");
  ASSERT_FALSE(number.empty());
  const auto pdf = std::filesystem::relative(report_of("reports", 1, ".pdf"), dir_).string();
  ASSERT_TRUE(std::filesystem::exists(dir_ / pdf)) << pdf;
  const auto out = lines_of(r.out);
  ASSERT_FALSE(out.empty());
  EXPECT_EQ(out.back(), "RESULT: PASS  certificate " + number + "  " + pdf) << r.out;

  const auto show = bench("show 1 --db bench.db");
  ASSERT_EQ(show.exit_code, 0) << show.err;
  EXPECT_NE(show.out.find("\n  verdict     PASS (model paper)\n"), std::string::npos) << show.out;
  EXPECT_NE(show.out.find("\n  certificate " + number + ", issued 20"), std::string::npos)
      << show.out;

  // A check of the same serial: no certificate, and its show says so.
  ASSERT_EQ(bench("run " + quote(repo("recipes/quick.json")) +
                  " --db bench.db --yes --quiet --serial MAG-SERIAL-0123456789-XYZ")
                .exit_code,
            0);
  EXPECT_NE(bench("show 2 --db bench.db").out.find("\n  certificate -\n"), std::string::npos);

  const auto list = bench("runs --db bench.db");
  ASSERT_EQ(list.exit_code, 0) << list.err;
  const auto rows = lines_of(list.out);
  ASSERT_EQ(rows.size(), 3u) << list.out;
  for (const auto& line : rows) EXPECT_LE(columns_of(line), 100u) << line;
  for (const char* header :
       {"id", "started (UTC)", "serial", "recipe", "purpose", "result", "certificate"})
    EXPECT_NE(rows[0].find(header), std::string::npos) << header << "\n" << list.out;
  EXPECT_NE(rows[2].find(number), std::string::npos) << list.out;
  EXPECT_NE(rows[2].find(" PASS "), std::string::npos) << list.out;
}

TEST_F(Certificate, RunsListsPurposeModelVerdictAndCertificate) {
  ASSERT_EQ(bench("run " + quick_calibration() + " --db bench.db --quiet").exit_code, 0);
  const auto list = bench("runs --db bench.db");
  ASSERT_EQ(list.exit_code, 0) << list.err;
  for (const char* word : {"purpose", "result", "certificate", "calibration", "PASS", "SIM-bench-"})
    EXPECT_NE(list.out.find(word), std::string::npos) << word << "\n" << list.out;
  const auto none = bench("runs --db bench.db --serial NOPE");
  EXPECT_EQ(none.exit_code, 0);
  EXPECT_EQ(none.out, "serial NOPE: no run in bench.db\n");
}

TEST_F(Certificate, TheMarkdownReportHasTheCertificateAndTheHistory) {
  const std::string recipe = quick_calibration();
  ASSERT_EQ(bench("run " + recipe + " --db bench.db --quiet --seed 1").exit_code, 0);
  ASSERT_EQ(bench("run " + recipe + " --db bench.db --quiet --seed 2").exit_code, 0);
  const std::string md = bench("report --serial SIM-0001 --db bench.db").out;
  EXPECT_NE(md.find("Calibration certificate No. SIM-bench-"), std::string::npos) << md;
  EXPECT_NE(md.find("## History of this serial"), std::string::npos) << md;
  EXPECT_NE(md.find("The corrected field conforms to the limit"), std::string::npos) << md;
}

TEST_F(Certificate, ThePdfIsReadableAndSaysWhoWhatAndTheVerdict) {
  spit(dir_ / "station.json", R"({"station": {"id": "CAGE2", "name": "Cage 2",
      "lab": {"name": "Magnetics Lab", "address": "1 Field Road", "accreditation_id": "D-K-1234"},
      "reference": {"description": "VMS-12 coil system", "certificate": "RC-2026-017",
                    "calibrated": "2026-03-01", "due": "2027-03-01"}}})");
  const auto r = bench("run " + quick_calibration() +
                       " --db bench.db --quiet --config station.json --operator 'A. Tech'");
  ASSERT_EQ(r.exit_code, 0) << r.err;
  const auto pdf = report_of("reports", 1, ".pdf");
  const auto info = bench("report --run 1 --db bench.db --format pdf --out copy.pdf");
  ASSERT_EQ(info.exit_code, 0);
  const std::string out = dir_.string() + "/pdf.txt";
  ASSERT_EQ(std::system(("pdftotext -layout " + quote(pdf.string()) + " " + quote(out)).c_str()), 0)
      << "pdftotext (Debian package poppler-utils)";
  const std::string text = slurp(out);
  const std::string number = Query(dir_ / "bench.db").text("SELECT number FROM certificates");
  // A simulated run of station CAGE2: SIM-, the station, the year, the file's book, the
  // first of its series.
  const std::string book =
      Query(dir_ / "bench.db").text("SELECT value FROM station WHERE key = 'book'");
  EXPECT_EQ(number.rfind("SIM-CAGE2-20", 0), 0u) << number;
  EXPECT_EQ(number.substr(number.size() - 14), "-" + book + "-000001") << number;
  for (const std::string& s :
       {std::string("CALIBRATION CERTIFICATE"), number, std::string("SIM-0001"),
        std::string("PASS"), std::string("Magnetics Lab"), std::string("D-K-1234"),
        std::string("RC-2026-017"), std::string("A. Tech"), std::string("Approved by"),
        std::string("page 1 of"), std::string("Hao Dong"), std::string("Coverage factors k")})
    EXPECT_NE(text.find(s), std::string::npos) << s;
  ASSERT_EQ(std::system(("pdfinfo " + quote(pdf.string()) + " > " + quote(out)).c_str()), 0);
  const std::string meta = slurp(out);
  EXPECT_NE(meta.find("Calibration certificate " + number), std::string::npos) << meta;
  const auto pages_at = meta.find("Pages:");
  ASSERT_NE(pages_at, std::string::npos) << meta;
  EXPECT_GE(std::atoi(meta.c_str() + pages_at + 6), 2) << meta;
}

TEST_F(Certificate, TheTemperatureAPromptRecordedIsAmongTheConditions) {
  // A lab's copy of the recipe asks for the thermometer's reading before the first step.
  json recipe = json::parse(slurp(dir_ / quick_calibration()));
  recipe["steps"].insert(recipe["steps"].begin(),
                         json{{"prompt",
                               {{"message", "Read the coil room's thermometer"},
                                {"record", "ambient_temperature_C"}}}});
  spit(dir_ / "lab.json", recipe.dump(2));
  // The first answer is not a temperature: it is asked again, and the second is kept.
  const auto r = bench("run lab.json --db bench.db --quiet --operator 'A. Tech'", "warm\n23,1\n");
  ASSERT_EQ(r.exit_code, 0) << r.err;
  EXPECT_NE(r.err.find("[answer: the ambient temperature in °C]"), std::string::npos) << r.err;
  const auto doc = json::parse(slurp(report_of("reports", 1)));
  const auto& env = doc.at("certificate").at("environment");
  EXPECT_EQ(env.at("ambient_temperature_C"), 23.1) << env;
  EXPECT_NE(env.at("recorded").get<std::string>().find("answered by A. Tech at 20"),
            std::string::npos)
      << env;
  const std::string out = dir_.string() + "/pdf.txt";
  ASSERT_EQ(std::system(
                ("pdftotext " + quote(report_of("reports", 1, ".pdf").string()) + " " + quote(out))
                    .c_str()),
            0);
  EXPECT_NE(slurp(out).find("ambient temperature 23.1 °C"), std::string::npos) << slurp(out);

  // Unattended, nothing is recorded, and the certificate says so.
  ASSERT_EQ(bench("run lab.json --db bench.db --quiet --yes").exit_code, 0);
  const auto second = json::parse(slurp(report_of("reports", 2)));
  EXPECT_TRUE(second.at("certificate").at("environment").empty());
  EXPECT_NE(slurp(report_of("reports", 2, ".md")).find("ambient temperature not recorded"),
            std::string::npos);
}

TEST_F(Certificate, ExportedSamplesAreEveryStoredSampleAsCsvPythonReads) {
  ASSERT_EQ(bench("run " + quote(repo("recipes/quick.json")) + " --db bench.db --quiet").exit_code,
            0);
  ASSERT_EQ(bench("export 1 --what samples --out samples.csv --db bench.db").exit_code, 0);
  const std::string count = dir_.string() + "/count.txt";
  const std::string py =
      "import csv,sys; r=list(csv.DictReader(open(sys.argv[1], newline='', encoding='utf-8'))); "
      "assert {'x_nT','y_nT','z_nT','valid'} <= set(r[0]); print(len(r))";
  ASSERT_EQ(std::system(("/usr/bin/python3 -c " + quote(py) + " " +
                         quote((dir_ / "samples.csv").string()) + " > " + quote(count))
                            .c_str()),
            0);
  Query q(dir_ / "bench.db");
  EXPECT_EQ(slurp(count), q.text("SELECT count(*) FROM samples") + "\n");
  for (const char* what : {"steps", "validation", "fits"}) {
    const auto csv = bench(std::string("export 1 --db bench.db --what ") + what);
    EXPECT_EQ(csv.exit_code, 0) << what;
    const auto js = bench(std::string("export 1 --db bench.db --format json --what ") + what);
    EXPECT_TRUE(json::parse(js.out).is_array()) << what;
  }
  EXPECT_EQ(bench("export 9 --db bench.db --what steps").exit_code, 2);
}

TEST_F(Certificate, CorrectReadsWhatASpreadsheetWrites) {
  ASSERT_EQ(bench("run " + quick_calibration() + " --db bench.db --quiet").exit_code, 0);
  const auto plain = bench("correct --serial SIM-0001 --db bench.db",
                           "x_nT,y_nT,z_nT,note\n278.7,2234.7,564.9,a\n");
  ASSERT_EQ(plain.exit_code, 0) << plain.err;
  const std::string corrected = plain.out.substr(plain.out.find('\n') + 1);
  const std::string tail = corrected.substr(corrected.find(",a,") + 3);
  // A byte-order mark, ';' with decimal commas, CRLF, a quoted field with a line break.
  const auto excel = bench(
      "correct --serial SIM-0001 --db bench.db",
      "\xEF\xBB\xBFnote;x_nT;y_nT;z_nT\r\n\"two\r\nlines; one field\";278,7;2234,7;564,9\r\n");
  ASSERT_EQ(excel.exit_code, 0) << excel.err;
  EXPECT_EQ(
      excel.out.rfind(
          "\xEF\xBB\xBFnote;x_nT;y_nT;z_nT;x_corr_nT;y_corr_nT;z_corr_nT;in_calibrated_range\r\n",
          0),
      0u)
      << excel.out;
  std::string decimal_comma = tail.substr(0, tail.find('\n'));
  std::replace(decimal_comma.begin(), decimal_comma.end(), ',', ';');
  std::replace(decimal_comma.begin(), decimal_comma.end(), '.', ',');
  EXPECT_NE(excel.out.find(decimal_comma + "\r\n"), std::string::npos)
      << "the same correction, written as it was read: " << excel.out;
  const auto tabs =
      bench("correct --serial SIM-0001 --db bench.db", "x_nT\ty_nT\tz_nT\n278.7\t2234.7\t564.9\n");
  ASSERT_EQ(tabs.exit_code, 0) << tabs.err;
  EXPECT_NE(tabs.out.find("x_nT\ty_nT\tz_nT\tx_corr_nT"), std::string::npos);
  const auto broken = bench("correct --serial SIM-0001 --db bench.db", "x_nT,y_nT,z_nT\n\"1,2,3\n");
  EXPECT_EQ(broken.exit_code, 2);
  EXPECT_NE(broken.err.find("not CSV"), std::string::npos) << broken.err;
}

}  // namespace
}  // namespace hb::e2e
