// What `bench serve` does with requests at the edge of HTTP and of its resources: duplicate
// and unsupported headers, the auth scheme's case, text that cannot be shown as typed, more
// connections than it has descriptors, and slow work that must not hold the other requests.
#include <sys/resource.h>
#include <unistd.h>

#include <algorithm>
#include <atomic>
#include <chrono>
#include <mutex>
#include <sstream>

#include "station_support.hpp"

namespace hb::server_test {
namespace {

bool has(const std::string& s, const std::string& part) {
  return s.find(part) != std::string::npos;
}

std::size_t responses_in(const std::string& bytes) {
  std::size_t n = 0;
  for (auto at = bytes.find("HTTP/1.1 "); at != std::string::npos;
       at = bytes.find("HTTP/1.1 ", at + 1))
    ++n;
  return n;
}

// A request body is read as strictly as a file: a repeated key would start the recipe of its
// last value unseen, and nesting past a few levels is no request the station takes.
TEST_F(StationTest, ARequestBodyWithARepeatedKeyOrDeepNestingIsRefused) {
  serve();
  Call dup;
  dup.method = http::verb::post;
  dup.target = "/api/runs";
  dup.body = R"({"recipe": "nope", "recipe": "quick"})";
  const auto r = call(dup);
  EXPECT_EQ(r.status, 400u) << r.body;
  EXPECT_NE(r.body.find("duplicate key 'recipe'"), std::string::npos) << r.body;
  Call deep = dup;
  deep.body = R"({"recipe": "quick", "x": )" + std::string(20, '[') + std::string(20, ']') + "}";
  const auto d = call(deep);
  EXPECT_EQ(d.status, 400u) << d.body;
  EXPECT_NE(d.body.find("nesting deeper than 8 levels"), std::string::npos) << d.body;
  EXPECT_EQ(get("/api/status").j()["state"], "idle");
}

TEST_F(StationTest, ADuplicateHostOrAnUnreadTransferCodingIsRefusedAndTheConnectionClosed) {
  serve();
  const std::string host = "Host: 127.0.0.1:" + std::to_string(port_) + "\r\n";
  const std::string twice =
      raw_exchange(port_, "GET /api/status HTTP/1.1\r\n" + host + host + "\r\n");
  EXPECT_TRUE(twice.starts_with("HTTP/1.1 400")) << twice;
  EXPECT_TRUE(has(twice, "more than one Host")) << twice;

  // A gzip-coded body must not be taken for an empty one, nor its bytes for a next request.
  const std::string smuggled = "GET /api/status HTTP/1.1\r\n" + host + "\r\n";
  for (const std::string coding : {"gzip", "gzip, chunked", "identity"}) {
    SCOPED_TRACE(coding);
    const std::string reply =
        raw_exchange(port_, "POST /api/prompt HTTP/1.1\r\n" + host +
                                "Content-Type: application/json\r\nTransfer-Encoding: " + coding +
                                "\r\n\r\n" + smuggled);
    EXPECT_TRUE(reply.starts_with("HTTP/1.1 400")) << reply;
    // (gzip, chunked is read as chunked, and its body is no chunk.)
    EXPECT_TRUE(has(reply, "Transfer-Encoding") || has(reply, "chunk")) << reply;
    EXPECT_EQ(responses_in(reply), 1u) << "the body was read as a request: " << reply;
  }
  // Chunked, which Beast reads, still works.
  const std::string chunked = raw_exchange(
      port_, "POST /api/prompt HTTP/1.1\r\n" + host +
                 "Content-Type: application/json\r\nTransfer-Encoding: chunked\r\n"
                 "Connection: close\r\n\r\n13\r\n{\"answer\": \"ready\"}\r\n0\r\n\r\n");
  EXPECT_TRUE(chunked.starts_with("HTTP/1.1 409")) << chunked;  // no prompt is waiting
}

TEST_F(StationTest, TheAuthSchemeIsCaseInsensitive) {
  spit(dir_ / "station.token", "s3cret-s3cret-s3cret\n");
  serve({"--token-file", "station.token"});
  for (const std::string scheme : {"Bearer", "bearer", "BEARER"}) {
    Call c;
    c.target = "/api/status";
    c.headers = {{"Authorization", scheme + " s3cret-s3cret-s3cret"}};
    EXPECT_EQ(request(port_, c, std::nullopt).status, 200u) << scheme;
  }
  Call wrong;
  wrong.target = "/api/status";
  wrong.headers = {{"Authorization", "Basic s3cret-s3cret-s3cret"}};
  EXPECT_REFUSED(request(port_, wrong, std::nullopt), 401);
}

TEST_F(StationTest, SerialsAndNamesWithControlOrBidiCharactersAreRefused) {
  serve();
  // NEL (U+0085), the line separator (U+2028), right-to-left override (U+202E), an escape,
  // and bytes that are not UTF-8.
  for (const std::string bad : {"SN\xC2\x85"
                                "1",
                                "SN\xE2\x80\xA8"
                                "1",
                                "SN-\xE2\x80\xAE"
                                "1",
                                "SN\x1b[2J"}) {
    SCOPED_TRACE(bad);
    json serial = {{"recipe", "quick"}};
    serial["serial"] = bad;
    const auto r1 = post("/api/runs", serial);
    EXPECT_REFUSED(r1, 400);
    EXPECT_TRUE(has(r1.body, "serial")) << r1.body;
    json name = {{"recipe", "quick"}};
    name["operator"] = bad;
    EXPECT_REFUSED(post("/api/runs", name), 400);
    // The command line refuses them too, before anything is stored.
    Child run(dir_,
              {HB_BENCH_EXE, "run", "recipes/quick.json", "--db", "cli.db", "--yes", "--quiet",
               "--serial", bad},
              "run");
    EXPECT_EQ(run.wait(), 2) << run.err();
    EXPECT_TRUE(has(run.err(), "--serial cannot be used")) << run.err();
    EXPECT_FALSE(fs::exists(dir_ / "cli.db"));
  }
  // Other scripts are names like any other.
  json fine = {{"recipe", "quick"}, {"serial", "SN-\xC3\xA9\xE6\x97\xA5"}, {"operator", "Zoë"}};
  EXPECT_EQ(post("/api/runs", fine).status, 201u);
}

// The CPU seconds a process has used so far (user and system), from /proc.
double cpu_s(pid_t pid) {
  std::istringstream in(slurp("/proc/" + std::to_string(pid) + "/stat"));
  std::string field;
  // After the command's parenthesis: state is field 3, utime 14 and stime 15.
  std::getline(in, field, ')');
  std::vector<std::string> rest;
  while (in >> field) rest.push_back(field);
  if (rest.size() < 13) return -1.0;
  return (std::stod(rest[11]) + std::stod(rest[12])) / static_cast<double>(sysconf(_SC_CLK_TCK));
}

// With more idle connections than descriptors, the station sheds the idle ones for new
// requests and waits between failed accepts instead of retrying them at once.
TEST_F(StationTest, MoreConnectionsThanDescriptorsNeitherSpinNorStarveNewRequests) {
  server_ = std::make_unique<Child>(
      dir_,
      std::vector<std::string>{"prlimit", "--nofile=100:100", HB_BENCH_EXE, "serve", "--db",
                               "bench.db", "--recipes", "recipes", "--report-dir", "reports",
                               "--listen", "127.0.0.1:0"},
      "serve");
  const std::string line = server_->first_line();
  ASSERT_EQ(line.rfind("serving http://", 0), 0u) << line << server_->err();
  port_ = static_cast<unsigned short>(std::stoi(line.substr(line.rfind(':') + 1)));
  ASSERT_EQ(get("/api/status").status, 200u);

  asio::io_context io;
  std::vector<std::unique_ptr<tcp::socket>> idle;
  for (int i = 0; i < 150; ++i) {
    auto s = std::make_unique<tcp::socket>(io);
    s->connect(tcp::endpoint(asio::ip::make_address("127.0.0.1"), port_));
    idle.push_back(std::move(s));
  }
  std::this_thread::sleep_for(300ms);
  const double before = cpu_s(server_->pid());
  const auto t0 = std::chrono::steady_clock::now();
  std::this_thread::sleep_for(1s);
  const double busy = (cpu_s(server_->pid()) - before) /
                      std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  EXPECT_LT(busy, 0.3) << "the station used " << busy * 100
                       << " % of a core holding idle connections";
  for (int i = 0; i < 5; ++i) {
    const auto t = std::chrono::steady_clock::now();
    EXPECT_EQ(get("/api/status").status, 200u);
    const double took_s =
        std::chrono::duration<double>(std::chrono::steady_clock::now() - t).count();
    EXPECT_LT(took_s, 2.0) << "request " << i << " waited " << took_s << " s";
  }
}

// A recipe of about `steps` plan steps (sweeps of distinct levels on every axis).
json long_recipe(std::size_t steps) {
  json r = json::parse(slurp(repo("recipes/quick.json")));
  r["recipe"] = "long";
  r["limits"]["max_field_nT"] = 1e6;
  json sweeps = json::array();
  for (std::size_t from = 1; from <= steps / 3; from += 10000)
    sweeps.push_back(
        {{"axis_sweep",
          {{"axes", {"x", "y", "z"}},
           {"levels_nT",
            {{"from", from}, {"to", std::min(steps / 3, from + 9999)}, {"step", 1}}}}}});
  r["steps"] = json::array({r["steps"][0]});
  for (const auto& s : sweeps) r["steps"].push_back(s);
  return r;
}

double seconds_since(std::chrono::steady_clock::time_point t0) {
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
}

// Listing a folder with a long recipe and rendering reports happen beside the I/O thread:
// the status stays prompt meanwhile, and the folder's recipes are read again only when they
// change.
TEST_F(StationTest, SlowListingsAndRendersDoNotHoldOtherRequests) {
  spit(dir_ / "recipes/long.json", long_recipe(60000).dump());
  serve();
  const auto start = post("/api/runs", {{"recipe", "quick"}});
  ASSERT_EQ(start.status, 201u) << start.body;
  const int64_t id = start.j()["id"].get<int64_t>();
  wait_run_end(id);

  // Not a time limit but an order: a status asked for while the listing is under way is
  // answered before the listing is, however fast or slow the machine.
  using Clock = std::chrono::steady_clock;
  Reply listing;
  double listing_s = 0.0;
  Clock::time_point listing_end;
  const auto t0 = Clock::now();
  std::thread lister([&] {
    listing = get("/api/recipes");
    listing_end = Clock::now();
    listing_s = seconds_since(t0);
  });
  std::this_thread::sleep_for(200ms);
  EXPECT_EQ(get("/api/status").status, 200u);
  const auto status_end = Clock::now();
  lister.join();
  EXPECT_LT(status_end, listing_end)
      << "the status waited for the recipe listing (" << listing_s << " s)";
  ASSERT_EQ(listing.status, 200u) << listing.body.substr(0, 500);
  const json list = listing.j();
  bool found = false;
  for (const auto& r : list["recipes"])
    if (r["name"] == "long") {
      found = true;
      EXPECT_TRUE(r["plan"].is_object()) << r["error"];
      EXPECT_GT(r["plan"]["steps"].size(), 59000u);
    }
  EXPECT_TRUE(found);
  EXPECT_EQ(list["default"], "long");  // no calibration here: the first recipe that loads

  // Unchanged files give the same listing again (from the cache: how much faster is the
  // benchmark's to say, bench_station_load --status-under-load); a changed one is read anew.
  const json again = get("/api/recipes").j();
  EXPECT_EQ(again, list);
  auto quick = json::parse(slurp(dir_ / "recipes/quick.json"));
  quick["description"] = "changed";
  spit(dir_ / "recipes/quick.json", quick.dump());
  const json relisted = get("/api/recipes").j();
  for (const auto& r : relisted["recipes"])
    if (r["name"] == "quick") {
      EXPECT_EQ(r["plan"]["description"], "changed");
    }

  // Twenty PDFs at once.
  // Twenty renders on two workers take many times one; ten status requests among them are all
  // answered before the renders are done.
  std::vector<std::thread> renders;
  std::atomic<int> pdfs{0};
  std::mutex ends_mutex;
  Clock::time_point last_render;
  for (int i = 0; i < 20; ++i)
    renders.emplace_back([&] {
      const auto r = get("/api/runs/" + std::to_string(id) + "/report.pdf");
      if (r.status == 200u && r.body.starts_with("%PDF")) ++pdfs;
      const std::lock_guard lock(ends_mutex);
      last_render = std::max(last_render, Clock::now());
    });
  std::this_thread::sleep_for(20ms);
  for (int i = 0; i < 10; ++i) EXPECT_EQ(get("/api/status").status, 200u);
  const auto statuses_end = Clock::now();
  for (auto& t : renders) t.join();
  EXPECT_EQ(pdfs, 20);
  EXPECT_LT(statuses_end, last_render) << "the status requests waited for the renders";
}

}  // namespace
}  // namespace hb::server_test
