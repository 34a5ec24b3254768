// Crash and resume: a real `bench run` process killed with
// SIGKILL at random moments; every time the file is intact, no sample of a completed step is
// missing, the next command finds the run interrupted, and `bench resume` completes it with
// parameters that match an uninterrupted run of the same seed within noise.
//
// Kill times (std::mt19937 seeded with kKillSeed, so the schedule is fixed; where the process
// really is at that moment depends on the machine, which is the point):
// - one kill in three: the run at full speed (~0.15 s of run between ~0.05 s of start-up and
//   ~0.03 s of analysis), killed at U(0, 250 ms) after the process started: start-up, the
//   schema, mid-transaction writes, the analysis and after the end;
// - the others: paced with `--sim-speed 4000` (the paper's 1778 s of lab time in
//   ~0.45 s), killed at U(0, 450 ms) after the run announced itself (its row exists), which
//   spreads them over the whole lab time line: mid-dwell with part of the dwell committed,
//   between steps, in power cycles.
// Where each kill landed is read back from the file, and most must land mid-run.
//
// HB_KILLS=N sets the number of kills (scripts/soak-kill.sh); the figures are printed.
#include <signal.h>

#include <algorithm>
#include <cmath>
#include <iostream>
#include <nlohmann/json.hpp>

#include "hb/calib/design.hpp"
#include "hb/calib/paper_data.hpp"
#include "hb/db/store.hpp"
#include "test_resume_support.hpp"

namespace hb::e2e {
namespace {

using nlohmann::json;

constexpr unsigned kKillSeed = 20240501;
constexpr int kDefaultKills = 24;
// k = 5: 24 parameters per resumed run, 24 runs in the suite (200 in the soak): the chance an
// honest difference exceeds 5σ anywhere is 576 × 5.7e-7 ≈ 3e-4 (0.3 % for the soak). Unlike
// a fixed-seed run, the resumed data vary with where the kill landed, so k is set for that.
constexpr double kSigmas = 5.0;

// σ of the paper recipe's parameters on the default simulated bench, from the design alone
// (as in test_paper_run.cpp): 5 nT noise, 6.667 nT counts, 0.5 nT coil noise, 3 nT session σ.
calib::PredictedSigmas paper_sigmas() {
  calib::PaperDesign d;
  d.levels_nT = calib::paper_sweep_levels_nT();
  d.samples_per_step = 100;
  d.sample_sigma_nT =
      calib::effective_sample_sigma_nT(5.0, 100000.0 / 15000.0, 0.5, calib::paper_A()).maxCoeff();
  d.sessions = 10;
  d.samples_per_session = 1200;
  d.session_sigma_nT = 3.0;
  return calib::predict_paper_sigmas(d);
}

// The largest |a − b| / (√2·σ) over B0, b, b_ij and A: two independent estimates differ by
// √2·σ. Resumed runs share their data before the resume point with the reference, so this is
// an upper bound of the honest spread.
double max_deviation_sigmas(const json& a, const json& b, const calib::PredictedSigmas& s) {
  double worst = 0.0;
  auto take = [&](double x, double y, double sigma) {
    worst = std::max(worst, std::abs(x - y) / (std::sqrt(2.0) * sigma));
  };
  for (std::size_t i = 0; i < 3; ++i) {
    const int ii = static_cast<int>(i);
    take(a["B0_nT"][i], b["B0_nT"][i], s.B0_nT[ii]);
    take(a["b_nT"][i], b["b_nT"][i], s.b_nT[ii]);
    for (std::size_t j = 0; j < 3; ++j) {
      const int jj = static_cast<int>(j);
      take(a["b_ij_nT"][i][j], b["b_ij_nT"][i][j], s.b_ij_nT(ii, jj));
      take(a["A"][i][j], b["A"][i][j], s.A(ii, jj));
    }
  }
  return worst;
}

int kill_count() {
  const char* env = std::getenv("HB_KILLS");
  return env && *env ? std::max(1, std::atoi(env)) : kDefaultKills;
}

class KillResume : public ProcessTest {};

struct Figures {
  int kills = 0, before_start = 0, mid_run = 0, during_analysis = 0, after_end = 0;
  int paced = 0, paced_mid_run = 0;
  int integrity_ok = 0, samples_ok = 0, interrupted_ok = 0, resumes_ok = 0;
  double max_dev_sigmas = 0.0;
};

TEST_F(KillResume, ARunKilledAtRandomMomentsIsFoundInterruptedAndResumesToTheSameCalibration) {
  const std::string recipe = repo("recipes/hmr2300-paper.json");
  const auto reference = bench("run " + quote(recipe) + " --db ref.db --quiet --report-dir ref");
  ASSERT_EQ(reference.exit_code, 0) << reference.err;
  const json ref = json::parse(slurp(report_of("ref", 1, ".json"))).at("parameters");
  const auto sigmas = paper_sigmas();

  std::mt19937 rng(kKillSeed);
  Figures f;
  const int n = kill_count();
  for (int i = 0; i < n; ++i) {
    SCOPED_TRACE("kill " + std::to_string(i));
    const bool paced = i % 3 != 0;
    const std::string name = "k" + std::to_string(i);
    const fs::path db = dir_ / (name + ".db");
    std::vector<std::string> args{
        "run", recipe, "--db", db.string(), "--quiet", "--report-dir", (dir_ / name).string()};
    if (paced) args.insert(args.end(), {"--sim-speed", "4000"});
    const fs::path out = dir_ / (name + ".out"), err = dir_ / (name + ".err");
    const pid_t pid = spawn(args, out, err);
    ASSERT_GT(pid, 0);
    double delay_ms = std::uniform_real_distribution<double>(0.0, paced ? 450.0 : 250.0)(rng);
    if (paced && !wait_for_text(pid, err, "run 1 (")) delay_ms = 0.0;
    std::this_thread::sleep_for(std::chrono::duration<double, std::milli>(delay_ms));
    kill(pid, SIGKILL);
    int status = 0;
    waitpid(pid, &status, 0);
    ++f.kills;
    f.paced += paced;

    // Where it died, read before any bench command touches the file.
    if (!fs::exists(db) ||
        Query(db).text("SELECT count(*) FROM sqlite_schema WHERE name = "
                       "'runs'") != "1" ||
        Query(db).text("SELECT count(*) FROM runs") == "0") {
      ++f.before_start;
      if (fs::exists(db)) {
        EXPECT_EQ(db::Store::open(db.string()).integrity_check(), "ok");
      }
      ++f.integrity_ok;
      continue;
    }
    std::string run_status, pending;
    {
      Query q(db);
      run_status = q.text("SELECT status FROM runs WHERE id = 1");
      pending = q.text("SELECT count(*) FROM steps WHERE run_id = 1 AND status <> 'completed'");
    }
    if (run_status == "completed") {
      ++f.after_end;
    } else if (pending == "0") {
      ++f.during_analysis;
    } else {
      ++f.mid_run;
      f.paced_mid_run += paced;
    }

    const std::string integrity = db::Store::open(db.string()).integrity_check();
    EXPECT_EQ(integrity, "ok");
    f.integrity_ok += integrity == "ok";
    // Every completed dwell holds exactly its planned valid samples; nothing is half kept.
    const auto short_steps = Query(db).rows(
        "SELECT st.idx, st.samples_planned, (SELECT count(*) FROM samples s WHERE "
        "s.step_id = st.id AND s.valid = 1) AS n FROM steps st WHERE st.run_id = 1 "
        "AND st.status = 'completed' AND st.kind = 'dwell' AND "
        "n <> st.samples_planned");
    EXPECT_TRUE(short_steps.empty())
        << "step " << short_steps[0][0] << ": " << short_steps[0][2] << " of " << short_steps[0][1];
    f.samples_ok += short_steps.empty();
    if (run_status == "completed") continue;

    const auto runs = bench("runs --db " + quote(db.string()));
    EXPECT_EQ(runs.exit_code, 0) << runs.err;
    {
      Query q(db);
      const bool interrupted = q.text("SELECT status FROM runs WHERE id = 1") == "interrupted" &&
                               q.text("SELECT reason FROM runs WHERE id = 1") ==
                                   "process died (pid " + std::to_string(pid) + ")";
      EXPECT_TRUE(interrupted) << q.text("SELECT status || ': ' || reason FROM runs");
      f.interrupted_ok += interrupted;
    }

    const auto resumed = bench("resume 1 --db " + quote(db.string()) + " --yes --quiet " +
                               "--report-dir " + quote((dir_ / name).string()));
    EXPECT_EQ(resumed.exit_code, 0) << resumed.out << resumed.err;
    bool ok = resumed.exit_code == 0;
    {
      Query q(db);
      ok = ok && q.text("SELECT status FROM runs WHERE id = 1") == "completed";
      ok = ok && q.text("SELECT count(*) FROM samples WHERE valid = 1") == "16400";
      ok = ok && q.text("SELECT count(*) FROM steps WHERE status <> 'completed'") == "0";
      ok = ok && q.text("SELECT count(*) FROM events WHERE kind = 'resumed'") == "1";
    }
    EXPECT_EQ(db::Store::open(db.string()).integrity_check(), "ok");
    EXPECT_TRUE(ok) << resumed.err;
    const fs::path doc = report_of(name, 1);
    if (ok && fs::exists(doc)) {
      const double dev =
          max_deviation_sigmas(json::parse(slurp(doc)).at("parameters"), ref, sigmas);
      EXPECT_LE(dev, kSigmas);
      f.max_dev_sigmas = std::max(f.max_dev_sigmas, dev);
      f.resumes_ok += dev <= kSigmas;
    }
    // Nothing of the dead process is left behind.
    for (const auto& entry : fs::directory_iterator(dir_))
      EXPECT_EQ(entry.path().string().find(name + ".db.run-"), std::string::npos) << entry.path();
  }

  const int resumable = f.kills - f.before_start - f.after_end;
  std::cout << "kill -9 figures: kills " << f.kills << ", mid-run " << f.mid_run
            << ", during analysis " << f.during_analysis << ", before start " << f.before_start
            << ", after end " << f.after_end << "; integrity ok " << f.integrity_ok << "/"
            << f.kills << ", completed steps whole " << f.samples_ok << "/"
            << f.kills - f.before_start << ", found interrupted " << f.interrupted_ok << "/"
            << resumable << ", resumes ok " << f.resumes_ok << "/" << resumable
            << ", paced mid-run " << f.paced_mid_run << "/" << f.paced
            << ", max parameter deviation " << f.max_dev_sigmas << " sigma (of sqrt(2) sigma)\n";
  EXPECT_EQ(f.integrity_ok, f.kills);
  EXPECT_EQ(f.interrupted_ok, resumable);
  EXPECT_EQ(f.resumes_ok, resumable);
  // The paced kills wait for the run to start and must mostly land mid-run, or the test would
  // prove little; the unpaced ones are free to land anywhere, from start-up to the report, and
  // how many land where depends on how loaded the machine is.
  EXPECT_GE(f.paced_mid_run * 10, f.paced * 6)
      << "only " << f.paced_mid_run << " of " << f.paced << " paced kills mid-run";
}

TEST_F(KillResume, ResumeUsesTheStoredRecipeAndCanBeInterruptedAndResumedAgain) {
  // The recipe file changes on disk after the start: the run goes on with what it stored.
  spit(dir_ / "recipe.json", slurp(repo("recipes/hmr2300-paper.json")));
  const pid_t pid =
      spawn({"run", "recipe.json", "--db", "bench.db", "--quiet", "--sim-speed", "4000"},
            dir_ / "run.out", dir_ / "run.err");
  kill_after_steps(pid, dir_ / "bench.db", 5);
  spit(dir_ / "recipe.json", "{ not a recipe");

  const pid_t again = spawn({"resume", "1", "--db", "bench.db", "--quiet", "--sim-speed", "4000"},
                            dir_ / "resume.out", dir_ / "resume.err");
  kill_after_steps(again, dir_ / "bench.db", 30);
  const auto r = bench("resume 1 --db bench.db --quiet");
  ASSERT_EQ(r.exit_code, 0) << r.out << r.err;
  EXPECT_NE(r.err.find("was interrupted: process died (pid " + std::to_string(again) + ")"),
            std::string::npos)
      << r.err;

  Query q(dir_ / "bench.db");
  EXPECT_EQ(q.text("SELECT status FROM runs WHERE id = 1"), "completed");
  EXPECT_EQ(q.text("SELECT count(*) FROM events WHERE kind = 'resumed'"), "2");
  EXPECT_EQ(q.text("SELECT count(*) FROM events WHERE kind = 'interrupted'"), "2");
  EXPECT_EQ(q.text("SELECT count(*) FROM samples WHERE valid = 1"), "16400");
  // Each resumption draws its own simulated noise.
  const auto seeds = q.rows(
      "SELECT substr(message, instr(message, 'seed')) FROM events WHERE "
      "kind = 'resumed'");
  ASSERT_EQ(seeds.size(), 2u);
  EXPECT_NE(seeds[0][0], seeds[1][0]);
}

TEST_F(KillResume, AZeroFieldSessionIsRedoneWholeFromItsPowerCycle) {
  const pid_t pid = spawn({"run", repo("recipes/hmr2300-paper.json"), "--db", "bench.db", "--quiet",
                           "--sim-speed", "4000"},
                          dir_ / "run.out", dir_ / "run.err");
  kill_after_steps(pid, dir_ / "bench.db", 3);
  // The session in progress: its power cycle, maybe done, and its dwell.
  int first_open = 0;
  {
    Query q(dir_ / "bench.db");
    first_open = std::stoi(q.text("SELECT min(idx) FROM steps WHERE status <> 'completed'"));
  }
  const auto r = bench("resume 1 --db bench.db --quiet");
  ASSERT_EQ(r.exit_code, 0) << r.err;
  Query q(dir_ / "bench.db");
  const int from = first_open - (first_open % 2);  // steps 2k, 2k+1: power cycle, dwell
  EXPECT_EQ(q.text("SELECT kind FROM steps WHERE idx = " + std::to_string(from)), "power_cycle");
  EXPECT_NE(q.text("SELECT message FROM events WHERE kind = 'resumed'")
                .find("at step " + std::to_string(from)),
            std::string::npos)
      << q.text("SELECT message FROM events WHERE kind = 'resumed'");
  // The redone steps were started after the resume; the ones before it were kept.
  const std::string resumed_at = q.text("SELECT at FROM events WHERE kind = 'resumed'");
  EXPECT_EQ(q.text("SELECT count(*) FROM steps WHERE idx >= " + std::to_string(from) +
                   " AND started_at < '" + resumed_at + "'"),
            "0");
}

TEST_F(KillResume, ResumeRefusesWhatItCannotHonestlyContinue) {
  ASSERT_EQ(bench("run " + quote(repo("recipes/quick.json")) + " --db bench.db --quiet").exit_code,
            0);
  auto r = bench("resume 1 --db bench.db --quiet");
  EXPECT_EQ(r.exit_code, 2);
  EXPECT_NE(r.err.find("run 1 is completed: only an interrupted run can be resumed"),
            std::string::npos)
      << r.err;
  r = bench("resume 7 --db bench.db --quiet");
  EXPECT_EQ(r.exit_code, 2);
  EXPECT_NE(r.err.find("run 7: no such run"), std::string::npos) << r.err;
  r = bench("resume 1 --db nowhere.db --quiet");
  EXPECT_EQ(r.exit_code, 2);

  // A stored recipe that no longer matches its hash is not trusted.
  {
    sqlite3* h = nullptr;
    ASSERT_EQ(sqlite3_open((dir_ / "bench.db").c_str(), &h), SQLITE_OK);
    ASSERT_EQ(sqlite3_exec(h,
                           "UPDATE runs SET status = 'interrupted', "
                           "recipe_text = replace(recipe_text, '\"samples\": 20', "
                           "'\"samples\": 21') WHERE id = 1",
                           nullptr, nullptr, nullptr),
              SQLITE_OK);
    ASSERT_EQ(sqlite3_changes(h), 1);
    sqlite3_close(h);
  }
  r = bench("resume 1 --db bench.db --quiet");
  EXPECT_EQ(r.exit_code, 2);
  EXPECT_NE(r.err.find("does not match its stored SHA-256"), std::string::npos) << r.err;
  EXPECT_EQ(Query(dir_ / "bench.db").text("SELECT status FROM runs WHERE id = 1"), "interrupted");
}

}  // namespace
}  // namespace hb::e2e
