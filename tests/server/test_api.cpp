// `bench serve` through its JSON API, as the page uses it: every endpoint, every refusal, the
// live feed, prompts, Abort, signals, and one run at a time per bench.
#include <sqlite3.h>

#include "station_support.hpp"

namespace hb::server_test {
namespace {

bool contains(const std::string& s, const std::string& part) {
  return s.find(part) != std::string::npos;
}

std::string names(const std::vector<Event>& events) {
  std::string out;
  for (const auto& e : events) out += e.name + " ";
  return out;
}

long long count(const fs::path& db, const std::string& sql) {
  sqlite3* h = nullptr;
  long long v = -1;
  if (sqlite3_open_v2(db.c_str(), &h, SQLITE_OPEN_READONLY, nullptr) == SQLITE_OK) {
    sqlite3_busy_timeout(h, 2000);
    sqlite3_stmt* st = nullptr;
    if (sqlite3_prepare_v2(h, sql.c_str(), -1, &st, nullptr) == SQLITE_OK &&
        sqlite3_step(st) == SQLITE_ROW)
      v = sqlite3_column_int64(st, 0);
    sqlite3_finalize(st);
  }
  sqlite3_close(h);
  return v;
}

std::string text(const fs::path& db, const std::string& sql) {
  sqlite3* h = nullptr;
  std::string v = "(none)";
  if (sqlite3_open_v2(db.c_str(), &h, SQLITE_OPEN_READONLY, nullptr) == SQLITE_OK) {
    sqlite3_busy_timeout(h, 2000);
    sqlite3_stmt* st = nullptr;
    if (sqlite3_prepare_v2(h, sql.c_str(), -1, &st, nullptr) == SQLITE_OK &&
        sqlite3_step(st) == SQLITE_ROW)
      v = reinterpret_cast<const char*>(sqlite3_column_text(st, 0));
    sqlite3_finalize(st);
  }
  sqlite3_close(h);
  return v;
}

// The shipped quick recipe as a calibration: a completed run of it earns a certificate.
void write_quick_calibration(const fs::path& recipes) {
  auto quick = json::parse(slurp(repo("recipes/quick.json")));
  quick["recipe"] = "quick-cal";
  quick["purpose"] = "calibration";
  spit(recipes / "quick-cal.json", quick.dump(2));
}

// The run a POST /api/runs started; fails the test otherwise.
int64_t started(const Reply& r) {
  EXPECT_EQ(r.status, 201u) << r.body;
  return r.j().value("id", int64_t{0});
}

TEST_F(StationTest, ServesThePageAndItsFilesAndNothingElse) {
  const std::string line = serve();
  EXPECT_EQ(line, "serving http://127.0.0.1:" + std::to_string(port_) + "/");
  const auto page = get("/");
  EXPECT_EQ(page.status, 200u);
  EXPECT_TRUE(contains(page.header("content-type"), "text/html")) << page.header("content-type");
  EXPECT_TRUE(contains(page.body, "<title>Bench station</title>"));
  EXPECT_TRUE(contains(page.header("content-security-policy"), "script-src 'self'"));
  EXPECT_EQ(get("/index.html").body, page.body);
  for (const char* file : {"/station.js", "/plot.js", "/station.css", "/favicon.svg"}) {
    const auto r = get(file);
    EXPECT_EQ(r.status, 200u) << file;
    EXPECT_FALSE(r.body.empty()) << file;
  }
  EXPECT_TRUE(contains(get("/station.js").header("content-type"), "javascript"));
  // Nothing outside the page's own files, however the path is spelt.
  for (const char* path : {"/bench.db", "/../bench.db", "/%2e%2e/%2e%2e/etc/passwd",
                           "/..%2fbench.db", "/index.html/../../recipes/quick.json",
                           "/recipes/quick.json", "/nope.html", "//etc/passwd"})
    EXPECT_REFUSED(get(path), 404);
  Call c;
  c.method = http::verb::post;
  c.target = "/";
  EXPECT_REFUSED(call(c), 405);
  EXPECT_REFUSED(get("/api/nope"), 404);
}

TEST_F(StationTest, AnIdleBenchShowsItsInstrumentsAndLiveReadings) {
  serve();
  const json s = wait_status([](const json& s) {
    return s["instruments"]["magnetometer"]["reading_nT"].is_array() &&
           s["instruments"]["coil"]["readback_nT"].is_array();
  });
  EXPECT_EQ(s["state"], "idle");
  EXPECT_TRUE(s["run"].is_null());
  EXPECT_TRUE(s["prompt"].is_null());
  const auto& in = s["instruments"];
  EXPECT_EQ(in["source"], "monitor");
  EXPECT_EQ(in["coil"]["identity"]["model"], "VMS-12");
  EXPECT_EQ(in["coil"]["identity"]["serial"], "SIM-VMS12-0001");
  EXPECT_EQ(in["coil"]["connected"], true);
  EXPECT_EQ(in["coil"]["output_on"], false);
  EXPECT_EQ(in["coil"]["interlock_ok"], true);
  EXPECT_EQ(in["coil"]["faults"], json::array());
  EXPECT_EQ(in["magnetometer"]["identity"]["serial"], "SIM-0001");
  EXPECT_EQ(s["sensor_serial"], "SIM-0001");
  EXPECT_EQ(in["power"]["on"], true);
  // Live: the sensor's reading is new at least twice a second.
  const std::string first = in["magnetometer"]["reading_at"];
  std::this_thread::sleep_for(500ms);
  EXPECT_NE(get("/api/status").j()["instruments"]["magnetometer"]["reading_at"], first);
  // The feed sends the bench too.
  Feed feed(port_);
  EXPECT_TRUE(feed.wait_event("bench", 5s)) << names(feed.events());
  EXPECT_EQ(feed.events().front().name, "status");
  EXPECT_TRUE(contains(feed.head(), "text/event-stream")) << feed.head();
}

TEST_F(StationTest, RecipesAreTheFolderStemsWithThePlanBenchCheckPrints) {
  serve();
  const auto r = get("/api/recipes");
  ASSERT_EQ(r.status, 200u) << r.body;
  std::map<std::string, json> by_name;
  const json list = r.j()["recipes"];
  for (const auto& item : list) by_name[item["name"].get<std::string>()] = item;
  // Not the schema (no recipe), not the link that leads outside the folder.
  EXPECT_EQ(by_name.count("recipe.schema"), 0u);
  EXPECT_EQ(by_name.count("escape"), 0u);
  ASSERT_EQ(by_name.count("quick"), 1u);
  ASSERT_EQ(by_name.count("broken"), 1u);
  EXPECT_TRUE(by_name["broken"]["plan"].is_null());
  EXPECT_TRUE(contains(by_name["broken"]["error"].get<std::string>(), "levls_nT"));
  const json& plan = by_name["quick"]["plan"];
  EXPECT_EQ(plan["steps"].size(), 12u);
  EXPECT_EQ(plan["total_samples"], 220);
  // The same estimate as `bench check --json` on the same bench.
  Child check(dir_,
              {"/bin/sh", "-c",
               std::string(HB_BENCH_EXE) + " check --json recipes/quick.json > check.json"},
              "check");
  ASSERT_EQ(check.wait(), 0) << check.err();
  const json cli = json::parse(slurp(dir_ / "check.json"));
  EXPECT_DOUBLE_EQ(plan["lab_time_s"].get<double>(), cli["lab_time_s"].get<double>());
  EXPECT_GT(plan["lab_time_s"].get<double>(), 40.0);  // the bench's own time is counted
}

TEST_F(StationTest, ARunFromStartToItsReports) {
  serve();
  wait_status([](const json& s) { return s["sensor_serial"] == "SIM-0001"; });
  Feed feed(port_);
  ASSERT_TRUE(feed.wait_event("status", 5s));
  const auto r = post("/api/runs", {{"recipe", "quick"}, {"operator", "Ada <i>L.</i>"}});
  const int64_t id = started(r);
  ASSERT_EQ(id, 1);
  EXPECT_EQ(r.header("location"), "/api/runs/1");
  ASSERT_TRUE(feed.wait_event("end")) << names(feed.events());
  const auto events = feed.events();
  // The feed carries the run as it goes, in order: its steps, samples, events, progress, end.
  std::map<std::string, int> seen;
  std::size_t first_step = 0, first_sample = 0, end_at = 0;
  for (std::size_t i = 0; i < events.size(); ++i) {
    const auto& n = events[i].name;
    if (!seen[n]++) {
      if (n == "step") first_step = i;
      if (n == "sample") first_sample = i;
    }
    if (n == "end") end_at = i;
  }
  for (const char* n : {"progress", "step", "sample", "event", "end"}) EXPECT_GT(seen[n], 0) << n;
  EXPECT_LT(first_step, first_sample);
  // After the end only the bench goes on (the station watches it again).
  for (std::size_t i = end_at + 1; i < events.size(); ++i) EXPECT_EQ(events[i].name, "bench");
  const json& end = events[end_at].data;
  EXPECT_EQ(end["id"], 1);
  EXPECT_EQ(end["status"], "completed");
  EXPECT_EQ(end["verdict"], "pass");
  for (const auto& e : events)
    if (e.name == "sample") {
      EXPECT_EQ(e.data["field_nT"].size(), 3u);
      EXPECT_TRUE(e.data.contains("t_s") && e.data.contains("step") && e.data.contains("valid"));
    }

  const json run = wait_run_end(id);
  EXPECT_EQ(run["status"], "completed");
  EXPECT_EQ(run["passed"], true);
  EXPECT_EQ(run["verdict"], "pass");
  EXPECT_TRUE(run["reason"].is_null());
  EXPECT_EQ(run["serial"], "SIM-0001");
  EXPECT_EQ(run["operator"], "Ada <i>L.</i>");
  EXPECT_EQ(run["steps"]["completed"], 12);
  EXPECT_EQ(run["samples"]["valid"], 220);
  ASSERT_TRUE(run["validation"].is_object()) << run.dump();
  EXPECT_EQ(run["validation"]["vectors"].size(), 2u);
  EXPECT_EQ(run["validation"]["passed"], true);
  EXPECT_EQ(run["models"].size(), 2u);
  EXPECT_FALSE(run["events"].empty());
  EXPECT_EQ(run["events"].back()["kind"], "safe-state");

  // The reports in every format the program renders, the certificate's PDF among them.
  EXPECT_EQ(run["reports"]["html"], "/api/runs/1/report.html");
  const auto rj = get("/api/runs/1/report.json");
  ASSERT_EQ(rj.status, 200u) << rj.body;
  EXPECT_EQ(rj.j()["serial"], "SIM-0001");
  const auto rh = get("/api/runs/1/report.html");
  ASSERT_EQ(rh.status, 200u);
  EXPECT_TRUE(contains(rh.header("content-type"), "text/html"));
  EXPECT_TRUE(contains(rh.header("content-security-policy"), "default-src 'none'"));
  // What the operator typed is text in the report, never markup.
  EXPECT_FALSE(contains(rh.body, "<i>L.</i>"));
  const auto rm = get("/api/runs/1/report.md");
  EXPECT_EQ(rm.status, 200u);
  EXPECT_TRUE(contains(rm.body, "SIM-0001"));
  const auto rp = get("/api/runs/1/report.pdf");
  ASSERT_EQ(rp.status, 200u);
  EXPECT_EQ(rp.header("content-type"), "application/pdf");
  EXPECT_EQ(rp.body.rfind("%PDF-", 0), 0u);
  EXPECT_TRUE(contains(rp.header("content-disposition"), "filename=\"SIM-0001_20"));
  EXPECT_REFUSED(get("/api/runs/1/report.exe"), 404);
  EXPECT_REFUSED(get("/api/runs/2/report.json"), 404);
  // The report files the run wrote, as `bench run` writes them.
  const std::string uuid = run["uuid"].get<std::string>().substr(0, 8);
  bool written = false;
  for (const auto& f : fs::directory_iterator(dir_ / "reports/SIM-0001"))
    written = written ||
              (contains(f.path().filename().string(), uuid) && f.path().extension() == ".html");
  EXPECT_TRUE(written) << "no reports/SIM-0001/SIM-0001_<date>_" << uuid << ".html";

  // History.
  const auto all = get("/api/runs").j()["runs"];
  ASSERT_EQ(all.size(), 1u);
  EXPECT_EQ(all[0]["verdict"], "pass");
  EXPECT_EQ(all[0]["recipe"], "quick");
  EXPECT_EQ(get("/api/runs?serial=SIM-0001").j()["runs"].size(), 1u);
  EXPECT_EQ(get("/api/runs?serial=SIM-0002").j()["runs"].size(), 0u);
  EXPECT_EQ(get("/api/runs?q=sim-00").j()["runs"].size(), 1u);
  EXPECT_EQ(get("/api/runs?limit=1").j()["runs"].size(), 1u);
  EXPECT_REFUSED(get("/api/runs?limit=0"), 400);
  EXPECT_REFUSED(get("/api/runs?colour=red"), 400);
  EXPECT_REFUSED(get("/api/runs/abc"), 400);
  EXPECT_REFUSED(get("/api/runs/0"), 400);
  EXPECT_REFUSED(get("/api/runs/99"), 404);
  EXPECT_EQ(get("/api/status").j()["last_run"]["id"], 1);
  Call del;
  del.method = http::verb::delete_;
  del.target = "/api/runs";
  const auto d = call(del);
  EXPECT_REFUSED(d, 405);
  EXPECT_EQ(d.header("allow"), "GET, POST");
}

TEST_F(StationTest, ARunCarriesItsCertificateNumberAsStored) {
  write_quick_calibration(dir_ / "recipes");
  serve();
  const int64_t cal = started(post("/api/runs", {{"recipe", "quick-cal"}, {"operator", "Ada"}}));
  const json run = wait_run_end(cal);
  ASSERT_EQ(run["status"], "completed") << run.dump();
  const std::string stored = text(
      dir_ / "bench.db", "SELECT number FROM certificates WHERE run_id = " + std::to_string(cal));
  ASSERT_NE(stored, "(none)");
  EXPECT_EQ(run["certificate"], stored);
  EXPECT_EQ(run["purpose"], "calibration");
  // A check measures and validates, and is never certified.
  const int64_t check = started(post("/api/runs", {{"recipe", "quick"}, {"operator", "Ada"}}));
  const json checked = wait_run_end(check);
  EXPECT_EQ(checked["status"], "completed");
  EXPECT_TRUE(checked["certificate"].is_null()) << checked["certificate"];
  EXPECT_EQ(checked["purpose"], "check");
  // The run list says the same.
  const json runs = get("/api/runs").j()["runs"];
  ASSERT_EQ(runs.size(), 2u);
  EXPECT_TRUE(runs[0]["certificate"].is_null());
  EXPECT_EQ(runs[1]["certificate"], stored);
}

TEST_F(StationTest, PowerCyclesRetriesAndFaultsReachTheFeedAsTheyAreStored) {
  // A sensor that falls silent mid-run: the read times out, the stream is restarted (a retry),
  // the silent sensor does not answer that either and the run fails. Then, on another bench, a
  // controller that latches a fault.
  spit(dir_ / "silent.json",
       json{{"sim", {{"faults", {{{"fault", "sensor_silent"}, {"at_s", 8.0}}}}}}}.dump());
  serve({"--config", "silent.json"});
  Feed feed(port_);
  const int64_t id = started(post("/api/runs", {{"recipe", "quick"}, {"operator", "Ada"}}));
  ASSERT_TRUE(feed.wait_event("end")) << names(feed.events());
  const json run = wait_run_end(id);
  std::map<std::string, int> fed, stored;
  for (const auto& e : feed.events())
    if (e.name == "event") ++fed[e.data["kind"].get<std::string>()];
  for (const auto& e : run["events"]) ++stored[e["kind"].get<std::string>()];
  // quick.json power-cycles before each of its two zero-field sessions.
  EXPECT_EQ(fed["power-cycle"], 2) << run["events"].dump();
  EXPECT_EQ(stored["power-cycle"], 2);
  EXPECT_EQ(fed["retry"], 1) << run["events"].dump();
  EXPECT_EQ(stored["retry"], 1);
  EXPECT_EQ(fed["failed"], 1);
  EXPECT_EQ(stored["failed"], 1);
  EXPECT_EQ(run["status"], "failed");
  EXPECT_TRUE(contains(run["reason"].get<std::string>(), "no reading")) << run["reason"];
  server_->signal(SIGTERM);
  EXPECT_EQ(server_->wait(), 0) << server_->err();

  spit(
      dir_ / "latch.json",
      json{{"sim", {{"faults", {{{"fault", "latch_fault"}, {"at_s", 8.0}, {"bits", 8}}}}}}}.dump());
  serve({"--config", "latch.json"});
  Feed faulted(port_);
  const int64_t second = started(post("/api/runs", {{"recipe", "quick"}, {"operator", "Ada"}}));
  ASSERT_TRUE(faulted.wait_event("end")) << names(faulted.events());
  const json failed = wait_run_end(second);
  EXPECT_EQ(failed["status"], "failed");
  bool fault_seen = false;
  for (const auto& e : faulted.events())
    fault_seen = fault_seen || (e.name == "event" && e.data["kind"] == "failed" &&
                                contains(e.data["message"].get<std::string>(), "over-temperature"));
  EXPECT_TRUE(fault_seen) << names(faulted.events());
}

TEST_F(StationTest, TheStepListShowsEachStepsMeasurementAgainstItsLimit) {
  serve();
  const int64_t id = started(post("/api/runs", {{"recipe", "quick"}, {"operator", "Ada"}}));
  const json run = wait_run_end(id);
  ASSERT_EQ(run["status"], "completed");
  const json& steps = run["step_list"];
  ASSERT_EQ(steps.size(), 12u) << run.dump();
  std::vector<json> validation;
  for (const auto& s : steps) {
    EXPECT_EQ(s["status"], "completed") << s.dump();
    if (s["kind"] != "dwell") continue;
    EXPECT_EQ(s["samples_valid"], s["samples_planned"]) << s.dump();
    // The coil's readback at the dwell's end, within the dwell's tolerance.
    EXPECT_LE(s["readback_error_nT"].get<double>(), s["field_tolerance_nT"].get<double>());
    ASSERT_TRUE(s["noise_nT"].is_array()) << s.dump();
    for (int i = 0; i < 3; ++i) {
      // The simulated sensor's noise is 5 nT per axis (docs/simulation.md), quantised to its
      // 6.7 nT counts: a standard deviation of a few nT, neither zero nor tens.
      EXPECT_GT(s["noise_nT"][i].get<double>(), 1.0) << s.dump();
      EXPECT_LT(s["noise_nT"][i].get<double>(), 15.0) << s.dump();
    }
    if (s["role"] == "validation") validation.push_back(s);
  }
  // Each validation dwell carries its vector's error from the validation table.
  const json& vectors = run["validation"]["vectors"];
  ASSERT_EQ(validation.size(), vectors.size());
  for (std::size_t k = 0; k < validation.size(); ++k) {
    double worst = 0.0;
    for (int i = 0; i < 3; ++i)
      worst = std::max(worst, std::abs(vectors[k]["error_nT"][i].get<double>()));
    EXPECT_DOUBLE_EQ(validation[k]["max_axis_error_nT"].get<double>(), worst);
    EXPECT_EQ(validation[k]["limit_per_axis_nT"], 50.0);
    EXPECT_EQ(validation[k]["decision"], vectors[k]["decision"]);
  }
}

TEST_F(StationTest, ThePickerOpensOnACalibrationOrTheConfigurationsChoice) {
  write_quick_calibration(dir_ / "recipes");
  spit(dir_ / "recipes/fault-matrix.json", slurp(repo("recipes/fault-matrix.json")));
  serve();
  json r = get("/api/recipes").j();
  // Not the folder's first by name (broken, escape, fault-matrix): its one calibration.
  EXPECT_EQ(r["default"], "quick-cal") << r.dump();
  for (const auto& item : r["recipes"]) {
    if (!item["plan"].is_object()) continue;
    EXPECT_EQ(item["plan"]["purpose"], item["name"] == "quick-cal" ? "calibration" : "check")
        << item["name"];
  }
  server_->signal(SIGTERM);
  EXPECT_EQ(server_->wait(), 0) << server_->err();

  spit(dir_ / "station.json", json{{"station", {{"default_recipe", "quick-prompt"}}}}.dump());
  serve({"--config", "station.json"});
  EXPECT_EQ(get("/api/recipes").j()["default"], "quick-prompt");
  server_->signal(SIGTERM);
  EXPECT_EQ(server_->wait(), 0) << server_->err();

  // A choice that does not load is passed over.
  spit(dir_ / "station.json", json{{"station", {{"default_recipe", "broken"}}}}.dump());
  serve({"--config", "station.json"});
  EXPECT_EQ(get("/api/recipes").j()["default"], "quick-cal");
}

TEST_F(StationTest, ARunFromThePageIsTheRunBenchRunMakes) {
  // Same seed, same bench: the station's views of the instruments change nothing the run
  // reads, so the calibration is the same to the last digit.
  serve({"--seed", "11"});
  const int64_t id = started(post("/api/runs", {{"recipe", "quick"}}));
  wait_run_end(id);
  const json station = get("/api/runs/1/report.json").j();
  server_->signal(SIGTERM);
  EXPECT_EQ(server_->wait(), 0) << server_->err();
  Child run(dir_,
            {HB_BENCH_EXE, "run", "recipes/quick.json", "--seed", "11", "--db", "cli.db",
             "--report-dir", "cli-reports", "--quiet"},
            "run");
  ASSERT_EQ(run.wait(), 0) << run.err();
  json cli;
  for (const auto& f : fs::directory_iterator(dir_ / "cli-reports/SIM-0001"))
    if (f.path().extension() == ".json") cli = json::parse(slurp(f.path()));
  EXPECT_EQ(station["parameters"], cli["parameters"]);
}

TEST_F(StationTest, StartingARunRefusesWhatIsWrongBeforeAnythingMoves) {
  serve();
  auto post_text = [&](const std::string& body, const std::string& type) {
    Call c;
    c.method = http::verb::post;
    c.target = "/api/runs";
    c.body = body;
    c.content_type = type;
    return call(c);
  };
  EXPECT_REFUSED(post_text(R"({"recipe":"quick"})", "text/plain"), 415);
  EXPECT_REFUSED(post_text(R"({"recipe":"quick"})", "application/x-www-form-urlencoded"), 415);
  EXPECT_REFUSED(post_text(R"({"recipe":"quick"})", ""), 415);
  EXPECT_REFUSED(post_text("recipe=quick", "application/json"), 400);
  EXPECT_REFUSED(post_text("[1, 2]", "application/json"), 400);
  EXPECT_REFUSED(post("/api/runs", json::object()), 400);
  EXPECT_REFUSED(post("/api/runs", {{"recipe", 7}}), 400);
  EXPECT_REFUSED(post("/api/runs", {{"recipe", "quick"}, {"colour", "red"}}), 400);
  EXPECT_REFUSED(post("/api/runs", {{"recipe", "quick"}, {"serial", "A\nB"}}), 400);
  EXPECT_REFUSED(post("/api/runs", {{"recipe", "quick"}, {"serial", "  "}}), 400);
  EXPECT_REFUSED(post("/api/runs", {{"recipe", "quick"}, {"serial", std::string(300, 'S')}}), 400);
  EXPECT_REFUSED(post("/api/runs", {{"recipe", "quick"}, {"operator", 3}}), 400);
  // Recipes only from the folder, by name.
  for (const char* name : {"nope", "../recipes/quick", "recipes/quick", "/etc/passwd", "escape",
                           ".hidden", "recipe.schema"}) {
    const auto r = post("/api/runs", {{"recipe", name}});
    if (std::string(name) == "recipe.schema")
      EXPECT_REFUSED(r, 400);  // a file of the folder, but not a recipe
    else
      EXPECT_REFUSED(r, 404);
  }
  const auto broken = post("/api/runs", {{"recipe", "broken"}});
  EXPECT_REFUSED(broken, 400);
  EXPECT_TRUE(contains(broken.body, "levls_nT")) << broken.body;
  // Nothing was stored, nothing moved.
  EXPECT_TRUE(get("/api/runs").j()["runs"].empty());
  EXPECT_EQ(get("/api/status").j()["state"], "idle");
  // A serial given is the run's, whatever the sensor says; ".json" may be given.
  const int64_t id = started(post("/api/runs", {{"recipe", "quick.json"}, {"serial", " DUT-42 "}}));
  EXPECT_EQ(wait_run_end(id)["serial"], "DUT-42");
}

TEST_F(StationTest, OneRunAtATimeAndAbortStopsItSafely) {
  serve({"--sim-speed", "10"});
  Feed feed(port_);
  const int64_t id = started(post("/api/runs", {{"recipe", "quick"}, {"operator", "Ada"}}));
  EXPECT_REFUSED(post("/api/runs", {{"recipe", "quick"}}), 409);
  // Once the sweep holds a field.
  ASSERT_TRUE(feed.wait_for([](const std::vector<Event>& es) {
    for (const auto& e : es)
      if (e.name == "step" && e.data["role"] == "fit" && e.data["state"] == "started") return true;
    return false;
  }));
  const json live = get("/api/status").j();
  EXPECT_EQ(live["state"], "running");
  EXPECT_EQ(live["run"]["id"], id);
  EXPECT_EQ(live["run"]["phase"], "acquiring");
  EXPECT_EQ(live["run"]["steps"], 12);
  EXPECT_EQ(live["instruments"]["source"], "run");
  EXPECT_EQ(live["instruments"]["coil"]["output_on"], true);
  EXPECT_TRUE(live["run"]["setpoint_nT"].is_array());
  EXPECT_GT(live["run"]["eta_s"].get<double>(), 0.0);

  Call wrong;
  wrong.method = http::verb::post;
  wrong.target = "/api/runs/1/abort";
  wrong.content_type = "text/plain";
  EXPECT_REFUSED(call(wrong), 415);
  EXPECT_REFUSED(post("/api/runs/7/abort", json::object()), 404);
  EXPECT_REFUSED(post("/api/runs/x/abort", json::object()), 400);
  const auto a = post("/api/runs/1/abort", {{"operator", "Ada"}});
  EXPECT_EQ(a.status, 202u) << a.body;
  const json run = wait_run_end(id);
  EXPECT_EQ(run["status"], "aborted");
  EXPECT_TRUE(contains(run["reason"].get<std::string>(), "Abort by Ada")) << run["reason"];
  EXPECT_TRUE(run["passed"].is_null());
  EXPECT_EQ(run["events"].back()["kind"], "safe-state");
  EXPECT_TRUE(contains(run["events"].back()["message"].get<std::string>(), "output off"));
  EXPECT_REFUSED(post("/api/runs/1/abort", json::object()), 409);
  ASSERT_TRUE(feed.wait_event("end", 10s));
  for (const auto& e : feed.events()) {
    if (e.name == "end") {
      EXPECT_EQ(e.data["status"], "aborted");
    }
  }
  // The bench is the station's again, and the next run may start.
  wait_status([](const json& s) { return s["instruments"]["source"] == "monitor"; });
  EXPECT_EQ(get("/api/runs/1/report.html").status, 404u);
}

TEST_F(StationTest, APromptIsAnsweredFromThePageAndRecordedWithWhoAndWhen) {
  serve();
  EXPECT_REFUSED(post("/api/prompt", {{"answer", "ok"}}), 409);  // nothing asks
  Feed feed(port_);
  const int64_t id = started(post("/api/runs", {{"recipe", "quick-prompt"}, {"operator", "Ada"}}));
  ASSERT_TRUE(feed.wait_event("prompt", 20s)) << names(feed.events());
  const json s = get("/api/status").j();
  EXPECT_EQ(s["state"], "prompt");
  EXPECT_EQ(s["prompt"]["message"], "Mount the sensor <b>DUT</b> & close the door");
  EXPECT_TRUE(s["prompt"]["since"].is_string());
  EXPECT_EQ(s["run"]["phase"], "prompt");
  // The run waits: nothing happens until someone answers.
  std::this_thread::sleep_for(300ms);
  EXPECT_EQ(get("/api/status").j()["state"], "prompt");

  Call wrong;
  wrong.method = http::verb::post;
  wrong.target = "/api/prompt";
  wrong.body = R"({"answer":"ok"})";
  wrong.content_type = "text/plain";
  EXPECT_REFUSED(call(wrong), 415);
  EXPECT_REFUSED(post("/api/prompt", json::object()), 400);
  EXPECT_REFUSED(post("/api/prompt", {{"answer", 5}}), 400);
  EXPECT_REFUSED(post("/api/prompt", {{"answer", "ok"}, {"by", "x"}}), 400);
  const auto a = post("/api/prompt", {{"answer", "mounted, door shut"}, {"operator", "Grace"}});
  ASSERT_EQ(a.status, 200u) << a.body;
  EXPECT_EQ(a.j()["by"], "Grace");
  EXPECT_TRUE(a.j()["at"].is_string());
  EXPECT_REFUSED(post("/api/prompt", {{"answer", "again"}}), 409);

  const json run = wait_run_end(id);
  EXPECT_EQ(run["status"], "completed");
  bool recorded = false;
  for (const auto& e : run["events"])
    if (e["kind"] == "prompt") {
      const std::string m = e["message"];
      recorded = contains(m, "Mount the sensor") && contains(m, "answered by Grace at ") &&
                 contains(m, a.j()["at"].get<std::string>()) && contains(m, "mounted, door shut");
      EXPECT_TRUE(recorded) << m;
    }
  EXPECT_TRUE(recorded) << run["events"].dump();
  // The feed closed the prompt.
  bool cleared = false;
  for (const auto& e : feed.events()) cleared = cleared || (e.name == "prompt" && e.data.is_null());
  EXPECT_TRUE(cleared);
}

TEST_F(StationTest, AbortWhileAPromptWaitsStopsTheRun) {
  serve();
  const int64_t id = started(post("/api/runs", {{"recipe", "quick-prompt"}}));
  wait_status([](const json& s) { return s["state"] == "prompt"; });
  EXPECT_EQ(post("/api/runs/" + std::to_string(id) + "/abort", json::object()).status, 202u);
  const json run = wait_run_end(id);
  EXPECT_EQ(run["status"], "aborted");
  EXPECT_TRUE(contains(run["reason"].get<std::string>(), "from the station")) << run["reason"];
  EXPECT_TRUE(get("/api/status").j()["prompt"].is_null());
}

TEST_F(StationTest, ListeningBeyondLoopbackNeedsAToken) {
  Child open(dir_, {HB_BENCH_EXE, "serve", "--listen", "0.0.0.0:0", "--recipes", "recipes"},
             "open");
  EXPECT_EQ(open.wait(), 2);
  EXPECT_TRUE(contains(open.err(), "bench: --listen 0.0.0.0:0 is not a loopback address"))
      << open.err();
  EXPECT_TRUE(contains(open.err(), "--token-file")) << open.err();
  spit(dir_ / "short.token", "abc\n");
  Child weak(dir_, {HB_BENCH_EXE, "serve", "--listen", "0.0.0.0:0", "--token-file", "short.token"},
             "weak");
  EXPECT_EQ(weak.wait(), 2);
  EXPECT_TRUE(
      contains(weak.err(), "bench: --token-file short.token: the token must be at least 16"))
      << weak.err();
  Child missing(dir_, {HB_BENCH_EXE, "serve", "--token-file", "nope.token"}, "missing");
  EXPECT_EQ(missing.wait(), 2);
  Child bad_listen(dir_, {HB_BENCH_EXE, "serve", "--listen", "127.0.0.1:99999"}, "bad");
  EXPECT_EQ(bad_listen.wait(), 2);
  EXPECT_TRUE(contains(bad_listen.err(), "bench: --listen")) << bad_listen.err();
  Child no_recipes(dir_, {HB_BENCH_EXE, "serve", "--recipes", "nowhere"}, "norecipes");
  EXPECT_EQ(no_recipes.wait(), 2);
  EXPECT_TRUE(contains(no_recipes.err(), "bench: --recipes nowhere: no such folder"))
      << no_recipes.err();
  Child paced_real(dir_,
                   {HB_BENCH_EXE, "serve", "--coil", "modbus-tcp://127.0.0.1:1502?unit=1", "--mag",
                    "hmr2300:///dev/null", "--power", "coil-relay", "--sim-speed", "5"},
                   "paced");
  EXPECT_EQ(paced_real.wait(), 2);
  // With a token, any address will do.
  spit(dir_ / "station.token", "0123456789abcdef0123\n");
  const std::string line = serve({"--listen", "0.0.0.0:0", "--token-file", "station.token"});
  EXPECT_TRUE(contains(line, "serving http://0.0.0.0:")) << line;
  token_ = "0123456789abcdef0123";
  EXPECT_EQ(get("/api/status").status, 200u);
}

TEST_F(StationTest, WithATokenEveryApiRequestCarriesIt) {
  spit(dir_ / "station.token", "  s3cret-s3cret-s3cret  \nignored\n");
  serve({"--token-file", "station.token"});
  const auto none = get("/api/status");
  EXPECT_REFUSED(none, 401);
  EXPECT_TRUE(contains(none.header("www-authenticate"), "Bearer"));
  token_ = "s3cret-s3cret-s3creX";
  EXPECT_REFUSED(get("/api/status"), 401);
  EXPECT_REFUSED(get("/api/runs"), 401);
  EXPECT_REFUSED(post("/api/runs", {{"recipe", "quick"}}), 401);
  token_ = "s3cret-s3cret";
  EXPECT_REFUSED(get("/api/status"), 401);
  token_ = "s3cret-s3cret-s3cret";
  const auto ok = get("/api/status");
  EXPECT_EQ(ok.status, 200u) << ok.body;
  EXPECT_EQ(ok.j()["station"]["token"], true);
  // The page itself holds no data: it loads without the token, then asks for it.
  token_.reset();
  EXPECT_EQ(get("/").status, 200u);
  EXPECT_EQ(get("/station.js").status, 200u);
  // The live feed too needs it.
  Feed denied(port_);
  std::this_thread::sleep_for(300ms);
  EXPECT_TRUE(contains(denied.head(), "401")) << denied.head();
  Feed allowed(port_, std::string("s3cret-s3cret-s3cret"));
  EXPECT_TRUE(allowed.wait_event("status", 5s));
}

TEST_F(StationTest, AHostThatIsNotTheStationsIsRefused) {
  serve();
  const std::string port = std::to_string(port_);
  for (const std::string& host :
       std::vector<std::string>{"evil.example:" + port, "evil.example", "127.0.0.1:1",
                                "127.0.0.2:" + port, "localhost.evil.example:" + port}) {
    Call c;
    c.target = "/api/status";
    c.host = host;
    EXPECT_REFUSED(call(c), 403);
    c.target = "/";
    EXPECT_REFUSED(call(c), 403);
  }
  for (const std::string& host :
       std::vector<std::string>{"127.0.0.1:" + port, "localhost:" + port, "LOCALHOST:" + port}) {
    Call c;
    c.target = "/api/status";
    c.host = host;
    EXPECT_EQ(call(c).status, 200u) << host;
  }
  Call none;
  none.target = "/api/status";
  none.no_host = true;
  EXPECT_REFUSED(call(none), 400);
}

TEST_F(StationTest, BadRequestsAndBrowsersThatComeAndGoNeverDisturbARun) {
  serve({"--sim-speed", "20"});
  const int64_t id = started(post("/api/runs", {{"recipe", "quick"}}));
  const std::string host = "Host: 127.0.0.1:" + std::to_string(port_) + "\r\n";
  // A page that stops reading, one that goes away, and pages that come and go.
  Feed stalled(port_, std::nullopt, false);
  auto gone = std::make_unique<Feed>(port_);
  ASSERT_TRUE(gone->wait_event("status", 5s));
  gone.reset();
  std::vector<std::string> replies;
  replies.push_back(raw_exchange(port_, "this is not HTTP\r\n\r\n"));
  replies.push_back(raw_exchange(
      port_, "GET / HTTP/1.1\r\n" + host + "X-Big: " + std::string(40000, 'x') + "\r\n\r\n"));
  replies.push_back(
      raw_exchange(port_, "POST /api/runs HTTP/1.1\r\n" + host +
                              "Content-Type: application/json\r\nContent-Length: 1000000\r\n\r\n" +
                              std::string(100000, '{')));
  replies.push_back(
      raw_exchange(port_,
                   "POST /api/prompt HTTP/1.1\r\n" + host +
                       "Content-Type: application/json\r\nContent-Length: 5\r\n\r\n{\"an",
                   false));
  replies.push_back(raw_exchange(port_, "GET /api/status HTTP/1.1\r\n" + host + "Conn", false));
  for (int i = 0; i < 5; ++i) {
    Feed brief(port_);
    brief.wait_event("progress", 2s);
    EXPECT_REFUSED(post("/api/runs", {{"recipe", "quick"}}), 409);
    EXPECT_REFUSED(post("/api/prompt", {{"answer", "yes"}}), 409);
    EXPECT_REFUSED(get("/api/runs/abc"), 400);
  }
  EXPECT_TRUE(contains(replies[0], "400")) << replies[0];
  EXPECT_TRUE(contains(replies[1], "413")) << replies[1];
  EXPECT_TRUE(contains(replies[2], "413")) << replies[2];
  const json run = wait_run_end(id);
  EXPECT_EQ(run["status"], "completed") << run.dump();
  EXPECT_EQ(run["steps"]["completed"], 12);
  EXPECT_EQ(run["samples"]["valid"], 220);
}

TEST_F(StationTest, SigtermStopsARunningRunSafelyThenTheStationExits) {
  serve({"--sim-speed", "10"});
  started(post("/api/runs", {{"recipe", "quick"}}));
  wait_status([](const json& s) { return s["run"].is_object() && s["run"]["step"] >= 3; });
  server_->signal(SIGTERM);
  EXPECT_EQ(server_->wait(30s), 3) << server_->err();
  const auto db = dir_ / "bench.db";
  EXPECT_EQ(count(db,
                  "SELECT count(*) FROM runs WHERE id = 1 AND status = 'aborted' AND "
                  "reason = 'stopped by the operator (signal)'"),
            1);
  EXPECT_EQ(count(db,
                  "SELECT count(*) FROM events WHERE run_id = 1 AND kind = 'safe-state' AND "
                  "message LIKE '%output off%'"),
            1);
  // An idle station just ends.
  serve();
  server_->signal(SIGINT);
  EXPECT_EQ(server_->wait(30s), 0) << server_->err();
}

TEST_F(StationTest, TheBenchIsLeasedToOneRunAtATimeBesideTheStationOrNot) {
  serve();
  wait_status([](const json& s) { return s["instruments"]["source"] == "monitor"; });
  // The station has the bench: a `bench run` on it is refused before anything moves.
  Child beside(dir_, {HB_BENCH_EXE, "run", "recipes/quick.json", "--db", "bench.db", "--quiet"},
               "beside");
  EXPECT_EQ(beside.wait(), 2);
  EXPECT_TRUE(contains(beside.err(), "bench: the bench of bench.db is in use (pid "))
      << beside.err();
  server_->signal(SIGTERM);
  ASSERT_EQ(server_->wait(), 0);

  // The reverse: a `bench run` has the bench; the station waits and refuses to start a run.
  Child running(dir_,
                {HB_BENCH_EXE, "run", "recipes/quick.json", "--db", "bench.db", "--quiet",
                 "--sim-speed", "4"},
                "running");
  for (int i = 0; i < 200 && count(dir_ / "bench.db",
                                   "SELECT count(*) FROM runs WHERE status = 'running'") < 1;
       ++i)
    std::this_thread::sleep_for(20ms);
  serve();
  // Until its first look at the instruments the station says "none" with no note yet.
  const json s = wait_status([](const json& s) {
    return s["instruments"]["source"] == "none" && s["instruments"]["note"].is_string();
  });
  EXPECT_TRUE(contains(s["instruments"]["note"].get<std::string>(), "in use")) << s.dump();
  const auto r = post("/api/runs", {{"recipe", "quick"}});
  EXPECT_REFUSED(r, 409);
  EXPECT_TRUE(contains(r.body, "running recipe 'quick'")) << r.body;
  // The refused start stored nothing.
  EXPECT_EQ(get("/api/runs").j()["runs"].size(), 1u);
  running.signal(SIGINT);
  EXPECT_EQ(running.wait(), 3) << running.err();
  // Once it is free the station watches it again.
  wait_status([](const json& s) { return s["instruments"]["source"] == "monitor"; }, 20s);
}

}  // namespace
}  // namespace hb::server_test
