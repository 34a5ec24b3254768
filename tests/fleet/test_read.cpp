// Reading from the central store: runs, show, report (every format) and correct --serial give
// what the bench's own database gives, and the history of a serial holds every bench's runs.
#include <gtest/gtest.h>

#include <cctype>

#include <nlohmann/json.hpp>

#include "fleet_support.hpp"

namespace hb::fleet_test {
namespace {

using nlohmann::json;

// Run ids are each store's own (the central store numbers every bench's runs together): a
// number after "run " or "run: ", or first on a line (a listing's id column), becomes '#'.
// By hand, not with <regex>: GCC 12 warns inside it in the sanitizer build.
std::string without_run_ids(const std::string& text) {
  auto word = [](char c) { return std::isalnum(static_cast<unsigned char>(c)) || c == '_'; };
  // The end of a whole number starting at `at`, or npos.
  auto number_end = [&](std::size_t at) {
    std::size_t end = at;
    while (end < text.size() && std::isdigit(static_cast<unsigned char>(text[end]))) ++end;
    return end > at && (end == text.size() || !word(text[end])) ? end : std::string::npos;
  };
  std::string out;
  std::size_t i = 0;
  bool line_start = true;
  while (i < text.size()) {
    std::size_t head = std::string::npos;  // where a number to hide starts
    if (line_start) {
      head = i;
      while (head < text.size() && text[head] == ' ') ++head;
    } else if (text.compare(i, 5, "run: ") == 0) {
      head = i + 5;
    } else if (text.compare(i, 4, "run ") == 0) {
      head = i + 4;
    }
    line_start = false;
    if (head != std::string::npos) {
      if (const auto end = number_end(head); end != std::string::npos) {
        out.append(text, i, head - i);
        out += '#';
        i = end;
        continue;
      }
    }
    out += text[i];
    line_start = text[i] == '\n';
    ++i;
  }
  return out;
}

// A Markdown report without its history section.
std::string without_history(const std::string& md) {
  const auto from = md.find("## History of this serial");
  if (from == std::string::npos) return md;
  const auto to = md.find("\n## ", from);
  return md.substr(0, from) + (to == std::string::npos ? "" : md.substr(to + 1));
}

class FleetRead : public FleetTest {
 protected:
  void SetUp() override {
    FleetTest::SetUp();
    if (HasFatalFailure()) return;
    a_cfg_ = station_config("a", "cage-1");
    b_cfg_ = station_config("b", "cage-2");
    // Calibrations: SN-1 on both benches (bench B later), SN-2 on bench A only; then a check
    // of SN-2 for a customer on bench A.
    const std::string cal = quick_calibration();
    ASSERT_EQ(calibrate("a.db", "SN-1", 1, a_cfg_, cal).exit_code, 0);
    ASSERT_EQ(calibrate("a.db", "SN-2", 2, a_cfg_, cal).exit_code, 0);
    ASSERT_EQ(calibrate("b.db", "SN-1", 3, b_cfg_, cal).exit_code, 0);
    ASSERT_EQ(calibrate("a.db", "SN-2", 4, a_cfg_, "recipes/quick.json", "--customer 'Acme Labs'")
                  .exit_code,
              0);
    ASSERT_EQ(sync("a.db", "--config " + a_cfg_).exit_code, 0);
    ASSERT_EQ(sync("b.db", "--config " + b_cfg_).exit_code, 0);
    pg_ = quote(uri_);
  }
  json report_json(const std::string& db, const std::string& serial,
                   const std::string& extra = "") {
    const auto r = bench("report --serial " + serial + " --format json --db " + db + " " + extra);
    EXPECT_EQ(r.exit_code, 0) << r.err;
    return json::parse(r.out);
  }
  int64_t central_id(const std::string& uuid) {
    return std::stoll(pg_text("SELECT id FROM runs WHERE uuid = '" + uuid + "'"));
  }
  std::string a_cfg_, b_cfg_, pg_;
};

TEST_F(FleetRead, AReportOfASerialCalibratedOnBothBenchesIsTheBenchReportWithTheWholeHistory) {
  const json central = report_json(pg_, "SN-1");
  const json b = report_json("b.db", "SN-1");
  const json a = report_json("a.db", "SN-1");
  // The latest calibration is bench B's, named as such.
  EXPECT_EQ(central["run"]["uuid"], b["run"]["uuid"]);
  EXPECT_EQ(central["run"]["station"], "cage-2");
  EXPECT_EQ(b["run"]["station"], "cage-2");
  EXPECT_EQ(central["run"]["id"], central_id(b["run"]["uuid"]));
  // Its certificate, as bench B numbered it.
  ASSERT_TRUE(b.contains("certificate")) << b.dump(1).substr(0, 2000);
  EXPECT_EQ(central["certificate"], b["certificate"]);
  EXPECT_EQ(b["certificate"]["number"].get<std::string>().rfind("SIM-cage-2-", 0), 0u)
      << b["certificate"];

  // Everything but the run's id and the history is the bench's own report, value for value.
  json c_rest = central, b_rest = b;
  for (json* d : {&c_rest, &b_rest}) {
    d->erase("history");
    (*d)["run"].erase("id");
  }
  EXPECT_EQ(c_rest, b_rest) << c_rest.dump(1).substr(0, 2000);

  // The history: both benches' calibrations of the serial, oldest first, each naming its bench.
  ASSERT_EQ(a["history"].size(), 1u);
  ASSERT_EQ(b["history"].size(), 1u);
  json expected = json::array({a["history"][0], b["history"][0]});
  expected[0]["run"] = central_id(a["run"]["uuid"]);
  expected[1]["run"] = central_id(b["run"]["uuid"]);
  // The drift of bench B's calibration from bench A's is known only where both are.
  json history = central["history"];
  EXPECT_FALSE(b["history"][0].contains("drift_in_U"));
  ASSERT_TRUE(history[1].contains("drift_in_U")) << history[1];
  history[1].erase("drift_in_U");
  EXPECT_EQ(history, expected);
  EXPECT_EQ(central["history"][0]["station"], "cage-1");
  EXPECT_EQ(central["history"][1]["station"], "cage-2");
  EXPECT_EQ(central["history"][0]["certificate"], a["certificate"]["number"]);
  EXPECT_EQ(central["history"][1]["certificate"], b["certificate"]["number"]);

  // Markdown and HTML: the same text but for the run ids (HTML also draws the history, which
  // only the central store has whole, so it is compared for the serial of one bench).
  for (const char* format : {"md", "html"}) {
    const auto from_pg =
        bench("report --serial SN-2 --format " + std::string(format) + " --db " + pg_);
    const auto from_a =
        bench("report --serial SN-2 --format " + std::string(format) + " --db a.db");
    ASSERT_EQ(from_pg.exit_code, 0) << from_pg.err;
    EXPECT_EQ(without_run_ids(from_pg.out), without_run_ids(from_a.out)) << format;
    EXPECT_NE(from_pg.out.find("cage-1"), std::string::npos) << format;
  }
  // SN-1's Markdown but for its history, which lists bench A's certificate only centrally.
  const auto md = bench("report --serial SN-1 --db " + pg_);
  const auto md_b = bench("report --serial SN-1 --db b.db");
  EXPECT_EQ(without_run_ids(without_history(md.out)), without_run_ids(without_history(md_b.out)));
  EXPECT_NE(without_history(md.out), md.out);
  for (const json* d : {&a, &b}) {
    const std::string number = (*d)["certificate"]["number"];
    EXPECT_NE(md.out.find("| " + number + " |"), std::string::npos) << number;
  }
  // By run id too, in the central store's numbering.
  const auto by_run = bench("report --run " + std::to_string(central_id(a["run"]["uuid"])) +
                            " --format json --db " + pg_);
  ASSERT_EQ(by_run.exit_code, 0) << by_run.err;
  EXPECT_EQ(json::parse(by_run.out)["run"]["uuid"], a["run"]["uuid"]);
}

TEST_F(FleetRead, ACheckRunReadsWithItsPurposeAndCustomerAndNoCertificate) {
  // The serial's report is its calibration; --recipe asks for the later check.
  EXPECT_EQ(report_json(pg_, "SN-2")["run"]["purpose"], "calibration");
  json central = report_json(pg_, "SN-2", "--recipe quick");
  json a = report_json("a.db", "SN-2", "--recipe quick");
  EXPECT_EQ(a["run"]["purpose"], "check");
  EXPECT_EQ(a["run"]["customer"], "Acme Labs");
  EXPECT_FALSE(a.contains("certificate"));
  EXPECT_EQ(central["run"]["id"], central_id(a["run"]["uuid"]));
  central["run"].erase("id");
  a["run"].erase("id");
  // The history is of the serial's calibrations: bench A's one, in each store's numbering.
  ASSERT_EQ(a["history"].size(), 1u);
  a["history"][0]["run"] = central["history"][0]["run"];
  EXPECT_EQ(central, a) << central.dump(1).substr(0, 2000);
  EXPECT_EQ(pg_text("SELECT purpose || '/' || customer FROM runs WHERE recipe_name = 'quick'"),
            "check/Acme Labs");
  for (const char* format : {"md", "html"}) {
    const auto from_pg = bench("report --serial SN-2 --recipe quick --format " +
                               std::string(format) + " --db " + pg_);
    const auto from_a =
        bench("report --serial SN-2 --recipe quick --format " + std::string(format) + " --db a.db");
    ASSERT_EQ(from_pg.exit_code, 0) << from_pg.err;
    EXPECT_EQ(without_run_ids(from_pg.out), without_run_ids(from_a.out)) << format;
  }
  // The HTML names the customer of a check too (Markdown only on a certificate).
  EXPECT_NE(
      bench("report --serial SN-2 --recipe quick --format html --db " + pg_).out.find("Acme Labs"),
      std::string::npos);
}

TEST_F(FleetRead, RunsShowAndCorrectReadTheSameFromEitherStore) {
  const auto runs_pg = bench("runs --serial SN-2 --db " + pg_);
  const auto runs_a = bench("runs --serial SN-2 --db a.db");
  ASSERT_EQ(runs_pg.exit_code, 0) << runs_pg.err;
  EXPECT_EQ(without_run_ids(runs_pg.out), without_run_ids(runs_a.out));
  // The listing names each run's purpose and the calibration's certificate.
  EXPECT_NE(runs_pg.out.find(" check "), std::string::npos) << runs_pg.out;
  EXPECT_NE(runs_pg.out.find(" calibration "), std::string::npos) << runs_pg.out;
  EXPECT_NE(runs_pg.out.find(" SIM-cage-1-"), std::string::npos) << runs_pg.out;
  const auto all = bench("runs --db " + pg_);
  EXPECT_EQ(std::count(all.out.begin(), all.out.end(), '\n'), 5);  // header and four runs
  // --limit cuts the listing the same way in both.
  const auto one_pg = bench("runs --serial SN-2 --limit 1 --db " + pg_);
  const auto one_a = bench("runs --serial SN-2 --limit 1 --db a.db");
  EXPECT_EQ(without_run_ids(one_pg.out), without_run_ids(one_a.out));
  EXPECT_NE(one_pg.out.find("1 older runs not shown"), std::string::npos) << one_pg.out;

  const json a2 = report_json("a.db", "SN-2");
  const auto show_pg =
      bench("show " + std::to_string(central_id(a2["run"]["uuid"])) + " --db " + pg_);
  const auto show_a = bench("show 2 --db a.db");
  ASSERT_EQ(show_pg.exit_code, 0) << show_pg.err;
  EXPECT_EQ(without_run_ids(show_pg.out), without_run_ids(show_a.out));
  EXPECT_NE(show_pg.out.find("events"), std::string::npos);
  EXPECT_EQ(bench("show 99 --db " + pg_).exit_code, 2);
  EXPECT_EQ(bench("report --serial NOPE --db " + pg_).exit_code, 2);

  e2e::spit(dir_ / "in.csv", "x_nT,y_nT,z_nT\n1000,2000,3000\n-500,0,12000\n");
  const auto cor_pg = bench("correct --serial SN-1 --in in.csv --db " + pg_);
  const auto cor_b = bench("correct --serial SN-1 --in in.csv --db b.db");
  ASSERT_EQ(cor_pg.exit_code, 0) << cor_pg.err;
  EXPECT_EQ(cor_pg.out, cor_b.out);
  EXPECT_FALSE(cor_pg.out.empty());

  // Exports: every kind and format gives the same bytes from either store.
  const std::string central = std::to_string(central_id(a2["run"]["uuid"]));
  for (const std::string what : {"samples", "steps", "validation", "fits"})
    for (const std::string format : {"csv", "json"}) {
      SCOPED_TRACE(what + " as " + format);
      const auto pg =
          bench("export " + central + " --what " + what + " --format " + format + " --db " + pg_);
      const auto local = bench("export 2 --what " + what + " --format " + format + " --db a.db");
      ASSERT_EQ(pg.exit_code, 0) << pg.err;
      EXPECT_FALSE(pg.out.empty());
      EXPECT_EQ(without_run_ids(pg.out), without_run_ids(local.out));
    }
}

}  // namespace
}  // namespace hb::fleet_test
