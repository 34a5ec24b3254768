// bench sync: two benches into one central store, idempotence, extension, conflicts, and what
// a bad or unreachable store gets.
#include <gtest/gtest.h>

#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>

#include <chrono>
#include <thread>

#include "fleet_support.hpp"

namespace hb::fleet_test {
namespace {

std::string synced_line(long long runs, long long samples, long long present) {
  return "synced " + std::to_string(runs) + (runs == 1 ? " run (" : " runs (") +
         std::to_string(samples) + " samples), " + std::to_string(present) + " already present\n";
}

class FleetSync : public FleetTest {};

TEST_F(FleetSync, TwoBenchesIntoOneStoreHoldEveryRowOfBoth) {
  // Bench A names itself; bench B keeps the id its database generated.
  const std::string a_cfg = station_config("a", "cage-1");
  ASSERT_EQ(calibrate("a.db", "SN-1", 1, a_cfg).exit_code, 0);
  ASSERT_EQ(calibrate("a.db", "SN-2", 2, a_cfg).exit_code, 0);
  // A failed run: the sensor sticks for longer than the bench tolerates.
  const std::string a_fail =
      station_config("a-fail", "cage-1",
                     R"("sim": {"faults": [{"fault": "sensor_stuck", "at_s": 6.0, "for_s": 60}]})");
  EXPECT_EQ(calibrate("a.db", "SN-4", 4, a_fail).exit_code, 3);
  ASSERT_EQ(calibrate("b.db", "SN-1", 3).exit_code, 0);
  add_dead_run("b.db", "SN-3");

  const auto a = sync("a.db", "--config " + a_cfg);
  ASSERT_EQ(a.exit_code, 0) << a.err;
  EXPECT_EQ(a.out, synced_line(3, sqlite_count(dir_ / "a.db", "SELECT count(*) FROM samples"), 0));
  const auto b = sync("b.db");
  ASSERT_EQ(b.exit_code, 0) << b.err;
  // The dead run was found interrupted and synced as such.
  EXPECT_NE(b.err.find("was interrupted"), std::string::npos) << b.err;
  EXPECT_EQ(b.out, synced_line(2, sqlite_count(dir_ / "b.db", "SELECT count(*) FROM samples"), 0));

  const auto la = local_counts("a.db"), lb = local_counts("b.db"), c = central_counts();
  for (const char* t : kRunTables) EXPECT_EQ(c.at(t), la.at(t) + lb.at(t)) << t;
  EXPECT_GT(c.at("samples"), 500);
  // The columns the benches' later schema versions added come along with their values.
  const std::string sessions = "SELECT count(power_session) * 1000 + sum(power_session) FROM steps";
  EXPECT_EQ(pg_count(sessions),
            sqlite_count(dir_ / "a.db", sessions) + sqlite_count(dir_ / "b.db", sessions));
  EXPECT_GT(pg_count(sessions), 0);
  EXPECT_EQ(pg_text("SELECT string_agg(purpose, ',' ORDER BY purpose) FROM runs"),
            "calibration,check,check,check,check");  // the dead run is a calibration
  EXPECT_EQ(pg_text("SELECT string_agg(status, ',' ORDER BY status) FROM runs"),
            "completed,completed,completed,failed,interrupted");
  // Keys: the UUID, and the bench each run came from.
  const std::string b_station = db::Store::open((dir_ / "b.db").string()).station_id();
  EXPECT_EQ(b_station.rfind("bench-", 0), 0u) << b_station;
  EXPECT_EQ(pg_text("SELECT station || ':' || count(*) FROM runs GROUP BY station ORDER BY 1"),
            b_station + ":2\ncage-1:3");
  EXPECT_EQ(pg_text("SELECT string_agg(id, ',' ORDER BY id) FROM stations"), b_station + ",cage-1");
  // Samples land in the partition of their run's month: two months here.
  EXPECT_EQ(pg_count("SELECT count(DISTINCT tableoid) FROM samples"), 2);
  EXPECT_EQ(pg_count("SELECT count(*) FROM samples_y2026m11"), 4);
  // The values are the bench's exactly, NULLs (SQLite's NaN) included.
  EXPECT_EQ(pg_text("SELECT x_nT::text || ' ' || y_nT::text || ' ' || z_nT::text FROM samples "
                    "WHERE month = '2026-11-01' AND seq = 1"),
            "0.3333333333333333 -2.5e-09 1e+300");

  // A second sync adds nothing and changes nothing.
  const std::string before = central_dump();
  const auto again = sync("a.db", "--config " + a_cfg);
  ASSERT_EQ(again.exit_code, 0) << again.err;
  EXPECT_EQ(again.out, synced_line(0, 0, 3));
  EXPECT_EQ(sync("b.db").out, synced_line(0, 0, 2));
  EXPECT_EQ(central_dump(), before);
}

TEST_F(FleetSync, RowsAddedToASyncedRunAreAddedAndItsCentralIdKept) {
  ASSERT_EQ(calibrate("a.db", "SN-1", 1).exit_code, 0);
  ASSERT_EQ(sync("a.db").exit_code, 0);
  const std::string id = pg_text("SELECT id FROM runs");
  const long long fits = pg_count("SELECT count(*) FROM fits");
  // A re-analysis on the bench adds fit and validation rows to the run.
  const auto fit = bench("fit 1 --model affine --db a.db");
  ASSERT_LE(fit.exit_code, 1) << fit.err;
  const auto s = sync("a.db");
  ASSERT_EQ(s.exit_code, 0) << s.err;
  EXPECT_EQ(s.out.rfind("synced 1 run (", 0), 0u) << s.out;
  EXPECT_EQ(pg_count("SELECT count(*) FROM fits"), fits + 1);
  EXPECT_EQ(pg_text("SELECT id FROM runs"), id);
  const auto local = local_counts("a.db"), central = central_counts();
  for (const char* t : kRunTables) EXPECT_EQ(central.at(t), local.at(t)) << t;
  EXPECT_EQ(sync("a.db").out, synced_line(0, 0, 1));
}

TEST_F(FleetSync, AnInterruptedRunSyncedThenResumedReplacesItsCentralCopy) {
  // A run paced at 20× real time, killed once it has stored samples.
  const std::string cmd = "cd " + quote(dir_.string()) + " && exec " + quote(HB_BENCH_EXE) +
                          " run " + quote(repo("recipes/quick.json")) +
                          " --db a.db --serial SN-1 --yes --quiet --sim-speed 20 "
                          "--report-dir reports >run.out 2>run.err";
  const pid_t pid = fork();
  if (pid == 0) {
    execl("/bin/sh", "sh", "-c", cmd.c_str(), static_cast<char*>(nullptr));
    _exit(127);
  }
  for (int i = 0; i < 20000; ++i) {
    std::this_thread::sleep_for(std::chrono::milliseconds(1));
    try {
      if (std::filesystem::exists(dir_ / "a.db") &&
          sqlite_count(dir_ / "a.db", "SELECT count(*) FROM samples") > 50)
        break;
    } catch (const std::runtime_error&) {
      // Not yet a bench database (its schema is being created).
    }
  }
  kill(pid, SIGKILL);
  waitpid(pid, nullptr, 0);

  const auto first = sync("a.db");
  ASSERT_EQ(first.exit_code, 0) << first.err;
  EXPECT_EQ(pg_text("SELECT status FROM runs"), "interrupted");
  const std::string id = pg_text("SELECT id FROM runs");

  const auto resumed = bench("resume 1 --db a.db --yes --quiet --report-dir reports");
  ASSERT_EQ(resumed.exit_code, 0) << resumed.err;
  const auto second = sync("a.db");
  ASSERT_EQ(second.exit_code, 0) << second.err;
  EXPECT_EQ(second.out.rfind("synced 1 run (", 0), 0u) << second.out;
  EXPECT_EQ(pg_text("SELECT id || ' ' || status FROM runs"), id + " completed");
  const auto local = local_counts("a.db"), central = central_counts();
  for (const char* t : kRunTables) EXPECT_EQ(central.at(t), local.at(t)) << t;
  EXPECT_EQ(sync("a.db").out, synced_line(0, 0, 1));
}

TEST_F(FleetSync, TheSameUuidWithOtherContentIsRefusedNamingTheRun) {
  ASSERT_EQ(calibrate("a.db", "SN-1", 1).exit_code, 0);
  ASSERT_EQ(calibrate("a.db", "SN-2", 2).exit_code, 0);
  ASSERT_EQ(sync("a.db").exit_code, 0);
  const std::string before = central_dump();
  const std::string uuid = pg_text("SELECT uuid FROM runs WHERE local_id = 2");

  // A copy of the bench's file in which run 2 was changed afterwards: once in a step, once in
  // what names the run.
  std::filesystem::copy_file(dir_ / "a.db", dir_ / "c.db");
  sqlite_exec(dir_ / "c.db", "UPDATE steps SET label = 'edited' WHERE run_id = 2 AND idx = 3");
  const auto c = sync("c.db");
  EXPECT_EQ(c.exit_code, 2) << c.err;
  EXPECT_EQ(c.out, synced_line(0, 0, 1));
  EXPECT_NE(c.err.find("bench: run 2 (" + uuid +
                       ") refused: the central store holds a "
                       "different run with this UUID"),
            std::string::npos)
      << c.err;
  EXPECT_NE(c.err.find("its steps differ"), std::string::npos) << c.err;
  EXPECT_NE(c.err.find("bench: 1 run not synced"), std::string::npos) << c.err;

  std::filesystem::copy_file(dir_ / "a.db", dir_ / "d.db");
  sqlite_exec(dir_ / "d.db", "UPDATE runs SET dut_serial = 'SN-9' WHERE id = 2");
  const auto d = sync("d.db");
  EXPECT_EQ(d.exit_code, 2) << d.err;
  EXPECT_NE(d.err.find(uuid + ") refused"), std::string::npos) << d.err;
  EXPECT_NE(d.err.find("another start, recipe or sensor"), std::string::npos) << d.err;
  // Never merged, never overwritten.
  EXPECT_EQ(central_dump(), before);
}

TEST_F(FleetSync, ACertificateIssuedAfterASyncIsAddedToTheRunsCentralCopy) {
  ASSERT_EQ(
      calibrate("a.db", "SN-1", 1, station_config("a", "cage-1"), quick_calibration()).exit_code,
      0);
  // As if a sync had run between the end of the run and the issue of its certificate.
  sqlite_exec(dir_ / "a.db",
              "CREATE TABLE saved AS SELECT * FROM certificates; DELETE FROM certificates");
  ASSERT_EQ(sync("a.db").exit_code, 0);
  EXPECT_EQ(pg_count("SELECT count(*) FROM certificates"), 0);
  const std::string id = pg_text("SELECT id FROM runs");
  sqlite_exec(dir_ / "a.db", "INSERT INTO certificates SELECT * FROM saved; DROP TABLE saved");

  const auto s = sync("a.db");
  ASSERT_EQ(s.exit_code, 0) << s.err;
  EXPECT_EQ(s.out.rfind("synced 1 run (", 0), 0u) << s.out;
  // A simulated run of station cage-1: SIM-, the station, the year, the file's book, the
  // first number of its series.
  const std::string book = db::Store::open((dir_ / "a.db").string()).book();
  EXPECT_EQ(pg_text("SELECT run_id || ' ' || number FROM certificates"),
            id + " SIM-cage-1-" + pg_text("SELECT substr(ended_at, 1, 4) FROM runs") + "-" + book +
                "-000001");
  const auto local = local_counts("a.db"), central = central_counts();
  for (const char* t : kRunTables) EXPECT_EQ(central.at(t), local.at(t)) << t;
  EXPECT_EQ(sync("a.db").out, synced_line(0, 0, 1));
}

TEST_F(FleetSync, TwoUnnamedBenchesNumberWithTheirOwnIdsAndSyncIntoOneStore) {
  const std::string cal = quick_calibration();
  ASSERT_EQ(calibrate("a.db", "SN-1", 1, "", cal).exit_code, 0);
  ASSERT_EQ(calibrate("b.db", "SN-2", 2, "", cal).exit_code, 0);
  ASSERT_EQ(sync("a.db").exit_code, 0);
  const auto b = sync("b.db");
  EXPECT_EQ(b.exit_code, 0) << b.err;
  // Each number starts with the id its bench is filed under centrally (after SIM-: the
  // simulated bench), and the two differ.
  EXPECT_EQ(pg_text("SELECT count(DISTINCT number) FROM certificates"), "2");
  EXPECT_EQ(pg_text("SELECT count(*) FROM certificates c JOIN runs r ON r.id = c.run_id "
                    "WHERE c.number LIKE 'SIM-' || r.station || '-%'"),
            "2");
}

TEST_F(FleetSync, ACertificateNumberAnotherRunHoldsIsRefusedAndTheOthersSynced) {
  const std::string cal = quick_calibration();
  ASSERT_EQ(calibrate("a.db", "SN-1", 1, "", cal).exit_code, 0);
  ASSERT_EQ(calibrate("b.db", "SN-2", 2, "", cal).exit_code, 0);
  ASSERT_EQ(calibrate("b.db", "SN-3", 3).exit_code, 0);  // a check: no certificate
  ASSERT_EQ(sync("a.db").exit_code, 0);
  const std::string number = pg_text("SELECT number FROM certificates");
  // Bench B gave a number of bench A's, as a copy of A's file that went on would.
  sqlite_exec(dir_ / "b.db", "UPDATE certificates SET number = '" + number + "'");
  const std::string a_station = db::Store::open((dir_ / "a.db").string()).station_id();
  const std::string b_uuid = db::Store::open((dir_ / "b.db").string()).run(1)->uuid;

  const auto b = sync("b.db");
  EXPECT_EQ(b.exit_code, 2) << b.err;
  EXPECT_EQ(b.out, synced_line(1,
                               sqlite_count(dir_ / "b.db",
                                            "SELECT count(*) FROM samples s JOIN steps st ON "
                                            "st.id = s.step_id WHERE st.run_id = 2"),
                               0));
  EXPECT_NE(
      b.err.find("bench: run 1 (" + b_uuid + ") refused: the central store holds certificate " +
                 number + " for another run (central run " +
                 pg_text("SELECT id FROM runs WHERE dut_serial = 'SN-1'") + ": run 1 of station " +
                 a_station + ")"),
      std::string::npos)
      << b.err;
  EXPECT_EQ(pg_text("SELECT string_agg(dut_serial, ',' ORDER BY dut_serial) FROM runs"),
            "SN-1,SN-3");
  EXPECT_EQ(pg_text("SELECT r.dut_serial FROM certificates c JOIN runs r ON r.id = c.run_id"),
            "SN-1");

  // The run itself with another number on a copy of its bench's file: its certificates differ.
  const std::string before = central_dump();
  std::filesystem::copy_file(dir_ / "a.db", dir_ / "c.db");
  sqlite_exec(dir_ / "c.db", "UPDATE certificates SET number = 'HB-0000-999999'");
  const auto c = sync("c.db");
  EXPECT_EQ(c.exit_code, 2) << c.err;
  EXPECT_NE(c.err.find("its certificates differ"), std::string::npos) << c.err;
  EXPECT_EQ(central_dump(), before);
}

TEST_F(FleetSync, BadOrUnreachableStoresAreRefusedWithTheirExitStatus) {
  ASSERT_EQ(calibrate("a.db", "SN-1", 1).exit_code, 0);
  const std::string before = e2e::slurp(dir_ / "a.db");

  const auto malformed = bench("sync --to 'postgresql://fleet:pw@host:notaport/db' --db a.db");
  EXPECT_EQ(malformed.exit_code, 2) << malformed.err;
  EXPECT_EQ(malformed.err.rfind("bench: postgresql://fleet@host:notaport/db: not a valid", 0), 0u)
      << malformed.err;
  EXPECT_EQ(malformed.err.find(":pw@"), std::string::npos) << malformed.err;
  EXPECT_EQ(bench("sync --to mysql://x/db --db a.db").exit_code, 2);
  EXPECT_EQ(bench("sync --db a.db").exit_code, 2);  // no target at all

  // Nothing listens on this port (the cluster's own is the only one we know is taken).
  const std::string closed = "postgresql://fleet:" + std::string(PgCluster::kPassword) +
                             "@127.0.0.1:1/db?connect_timeout=3";
  const auto unreachable = bench("sync --to " + quote(closed) + " --db a.db");
  EXPECT_EQ(unreachable.exit_code, 3) << unreachable.err;
  EXPECT_NE(unreachable.err.find("bench: central store postgresql://fleet@127.0.0.1:1/db"),
            std::string::npos)
      << unreachable.err;
  EXPECT_EQ(unreachable.err.find(PgCluster::kPassword), std::string::npos) << unreachable.err;

  // A bench database nobody made is not created by a sync.
  EXPECT_EQ(sync("none.db").exit_code, 2);
  EXPECT_FALSE(std::filesystem::exists(dir_ / "none.db"));
  EXPECT_EQ(e2e::slurp(dir_ / "a.db"), before);
}

TEST_F(FleetSync, PasswordsComeFromTheUriThePassfileOrTheEnvironmentAndAreNeverShown) {
  ASSERT_EQ(calibrate("a.db", "SN-1", 1).exit_code, 0);
  pg().exec(db_, "GRANT ALL ON SCHEMA public TO fleet");
  const std::string tcp = pg().tcp_uri(db_);
  const std::string pw = PgCluster::kPassword;

  // No password at all: refused by the server, exit 3.
  const auto none = bench("sync --to " + quote(tcp) + " --db a.db", "", "PGPASSFILE=/dev/null");
  EXPECT_EQ(none.exit_code, 3) << none.err;
  EXPECT_NE(none.err.find("password"), std::string::npos) << none.err;

  // A wrong password in the URI: refused, and not repeated.
  const std::string wrong =
      "postgresql://fleet:Wr0ngPassw0rd@127.0.0.1:" + std::to_string(pg().port()) + "/" + db_;
  const auto bad = bench("sync --to " + quote(wrong) + " --db a.db", "", "PGPASSFILE=/dev/null");
  EXPECT_EQ(bad.exit_code, 3);
  EXPECT_EQ(bad.err.find("Wr0ngPassw0rd"), std::string::npos) << bad.err;
  EXPECT_NE(bad.err.find("postgresql://fleet@127.0.0.1:"), std::string::npos) << bad.err;

  // From PGPASSFILE.
  e2e::spit(dir_ / "pgpass", "127.0.0.1:*:*:fleet:" + pw + "\n");
  std::filesystem::permissions(
      dir_ / "pgpass", std::filesystem::perms::owner_read | std::filesystem::perms::owner_write);
  const auto passfile = bench("sync --to " + quote(tcp) + " --db a.db", "",
                              "PGPASSFILE=" + quote((dir_ / "pgpass").string()));
  ASSERT_EQ(passfile.exit_code, 0) << passfile.err;
  EXPECT_EQ(passfile.out.rfind("synced 1 run (", 0), 0u);
  // From the environment, and in the URI: both work, neither is shown.
  const auto env = bench("sync --to " + quote(tcp) + " --db a.db", "",
                         "PGPASSFILE=/dev/null PGPASSWORD=" + quote(pw));
  EXPECT_EQ(env.exit_code, 0) << env.err;
  EXPECT_EQ(env.out, synced_line(0, 0, 1));
  const std::string with_pw =
      "postgresql://fleet:" + pw + "@127.0.0.1:" + std::to_string(pg().port()) + "/" + db_;
  const auto in_uri = bench("runs --db " + quote(with_pw), "", "PGPASSFILE=/dev/null");
  EXPECT_EQ(in_uri.exit_code, 0) << in_uri.err;
  // A message that names the store names it without the password.
  const auto missing = bench("show 99 --db " + quote(with_pw), "", "PGPASSFILE=/dev/null");
  EXPECT_EQ(missing.exit_code, 2);
  EXPECT_NE(missing.err.find("no such run in postgresql://fleet@127.0.0.1:"), std::string::npos)
      << missing.err;
  for (const auto& r : {passfile, env, in_uri, missing}) {
    EXPECT_EQ(r.out.find(pw), std::string::npos);
    EXPECT_EQ(r.err.find(pw), std::string::npos);
  }
  // Nor in the central store's own record of the run.
  EXPECT_EQ(pg_count("SELECT count(*) FROM events WHERE message LIKE '%" + pw + "%'"), 0);
}

TEST_F(FleetSync, TlsIsUsedWhenTheUriAsksForItAndAServerThatCannotBeVerifiedIsRefused) {
  ASSERT_EQ(calibrate("a.db", "SN-1", 1).exit_code, 0);
  const std::string env = "PGPASSFILE=/dev/null PGPASSWORD=" + quote(PgCluster::kPassword);
  // The TLS-only database admits no plain connection: the refusal is the server's.
  const std::string base = pg().tcp_uri(PgCluster::kTlsDatabase);
  const auto plain = bench("sync --to " + quote(base + "?sslmode=disable") + " --db a.db", "", env);
  EXPECT_EQ(plain.exit_code, 3) << plain.err;
  EXPECT_NE(plain.err.find("no encryption"), std::string::npos) << plain.err;
  // sslmode=require is passed to libpq and the sync goes over TLS.
  const auto tls = bench("sync --to " + quote(base + "?sslmode=require") + " --db a.db", "", env);
  ASSERT_EQ(tls.exit_code, 0) << tls.err;
  EXPECT_EQ(tls.out.rfind("synced 1 run (", 0), 0u) << tls.out;
  // verify-full checks the server's certificate against the given root ...
  const auto verified =
      bench("runs --db " +
                quote(base + "?sslmode=verify-full&sslrootcert=" + pg().certificate().string()),
            "", env);
  EXPECT_EQ(verified.exit_code, 0) << verified.err;
  // ... and refuses a server whose certificate that root did not sign.
  const auto other = dir_ / "other.crt";
  ASSERT_EQ(std::system(("openssl req -x509 -newkey rsa:2048 -nodes -days 1 -subj /CN=127.0.0.1 "
                         "-keyout " +
                         quote((dir_ / "other.key").string()) + " -out " + quote(other.string()) +
                         " >/dev/null 2>&1")
                            .c_str()),
            0);
  const auto forged = bench(
      "runs --db " + quote(base + "?sslmode=verify-full&sslrootcert=" + other.string()), "", env);
  EXPECT_EQ(forged.exit_code, 3) << forged.err;
  EXPECT_NE(forged.err.find("certificate verify failed"), std::string::npos) << forged.err;
}

TEST_F(FleetSync, TheCentralSchemaIsVersionedAndANewerOneRefused) {
  ASSERT_EQ(calibrate("a.db", "SN-1", 1).exit_code, 0);
  // Reading a store nobody synced to creates nothing.
  const auto empty = bench("runs --db " + quote(uri_));
  EXPECT_EQ(empty.exit_code, 2) << empty.err;
  EXPECT_NE(empty.err.find("no bench central store here"), std::string::npos) << empty.err;
  EXPECT_EQ(pg_count("SELECT count(*) FROM pg_tables WHERE schemaname = 'public'"), 0);

  ASSERT_EQ(sync("a.db").exit_code, 0);
  EXPECT_EQ(pg_text("SELECT string_agg(version::text, ',' ORDER BY version) FROM schema_version"),
            "1,2,3,4,5");
  pg().exec(db_, "INSERT INTO schema_version (version) VALUES (99)");
  const auto newer = sync("a.db");
  EXPECT_EQ(newer.exit_code, 3);
  EXPECT_NE(newer.err.find("schema version 99 but this software knows versions up to 5"),
            std::string::npos)
      << newer.err;
  const auto read = bench("runs --db " + quote(uri_));
  EXPECT_EQ(read.exit_code, 3);
}

TEST_F(FleetSync, ADatabaseOfAnotherProgramIsNotTakenOver) {
  ASSERT_EQ(calibrate("a.db", "SN-1", 1).exit_code, 0);
  pg().exec(db_, "CREATE TABLE runs (x integer)");
  const auto r = sync("a.db");
  EXPECT_EQ(r.exit_code, 3);
  EXPECT_NE(r.err.find("not a bench central store"), std::string::npos) << r.err;
}

}  // namespace
}  // namespace hb::fleet_test
