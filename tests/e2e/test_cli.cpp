// The command line speaks in one voice: parse errors start with "bench:", exit 2 and suggest
// the nearest command or option; help names the program and every environment variable and
// default; the version names the commit.

#include <algorithm>
#include <cctype>
#include <vector>

#include "e2e_support.hpp"
#include "test_resume_support.hpp"

namespace hb::e2e {
namespace {

class Cli : public BenchTest {};

const char* const kCommands[] = {"run",    "resume",  "check", "fit",  "runs",           "show",
                                 "report", "correct", "sim",   "safe", "calibrate-coils"};

TEST_F(Cli, ParseErrorsSpeakAsBenchAndSuggestTheNearestOption) {
  const auto r = bench("run r.json --seriall X");
  EXPECT_EQ(r.exit_code, 2);
  EXPECT_EQ(r.err.rfind("bench: run: unknown option '--seriall' (did you mean --serial?)", 0), 0u)
      << r.err;
  const auto rep = bench("report --serail SN");
  EXPECT_EQ(rep.exit_code, 2);
  EXPECT_NE(rep.err.find("did you mean --serial?"), std::string::npos) << rep.err;
  // Nothing near enough: no guess, but the help to read.
  const auto far = bench("check r.json --zzzzzzzz");
  EXPECT_EQ(far.exit_code, 2);
  EXPECT_EQ(far.err.find("did you mean"), std::string::npos) << far.err;
  EXPECT_NE(far.err.find("see 'bench check --help'"), std::string::npos) << far.err;
}

TEST_F(Cli, AnUnknownCommandGetsTheNearestCommand) {
  for (const auto& [typed, meant] :
       {std::pair{"rnu", "run"}, {"rport", "report"}, {"chek", "check"}}) {
    const auto r = bench(typed);
    EXPECT_EQ(r.exit_code, 2);
    EXPECT_EQ(r.err, std::string("bench: unknown command '") + typed + "' (did you mean " + meant +
                         "?)\n");
  }
  const auto none = bench("");
  EXPECT_EQ(none.exit_code, 2);
  EXPECT_EQ(none.err.rfind("bench: no command given", 0), 0u) << none.err;
}

TEST_F(Cli, HelpOfEveryCommandNamesTheProgramTheEnvironmentAndTheDefaults) {
  for (const char* c : kCommands) {
    const auto help = bench(std::string("help ") + c);
    ASSERT_EQ(help.exit_code, 0) << c << ": " << help.err;
    EXPECT_EQ(help.out, bench(std::string(c) + " --help").out) << c;
    EXPECT_NE(help.out.find(std::string("Usage: bench ") + c), std::string::npos) << help.out;
    EXPECT_EQ(help.out.find(HB_BENCH_EXE), std::string::npos) << "no build path: " << help.out;
    // Whatever reads the database says where it comes from and what the default is.
    if (help.out.find("--db") != std::string::npos) {
      EXPECT_NE(help.out.find("=bench.db"), std::string::npos) << c;
      EXPECT_NE(help.out.find("Env:BENCH_DB"), std::string::npos) << c;
    }
  }
  EXPECT_NE(bench("help report").out.find("--format TEXT:{json,html,md,pdf}=md"),
            std::string::npos);
  EXPECT_NE(bench("help run").out.find("--report-dir TEXT=reports"), std::string::npos);
  const auto top = bench("help");
  EXPECT_EQ(top.exit_code, 0);
  for (const char* c : kCommands) EXPECT_NE(top.out.find(c), std::string::npos) << c;
  EXPECT_EQ(bench("help frobnicate").exit_code, 2);
}

TEST_F(Cli, BenchDbFromTheEnvironmentIsUsedWhenNoFlagIsGiven) {
  const auto r = bench("runs");  // no database in the test folder: refused, naming the default
  EXPECT_EQ(r.exit_code, 2);
  EXPECT_NE(r.err.find("bench.db: no such database"), std::string::npos) << r.err;
  const auto env = bench("runs", "", "BENCH_DB=elsewhere.db");
  EXPECT_EQ(env.exit_code, 2);
  EXPECT_NE(env.err.find("elsewhere.db: no such database"), std::string::npos) << env.err;
}

// "bench (helmholtz-bench) X.Y.Z, commit <12 hex digits>[-dirty]" or "..., commit unknown".
// Checked by hand: GCC 12's <regex> trips -Wmaybe-uninitialized in the sanitizer build.
bool is_version_line(const std::string& s) {
  const std::string head = "bench (helmholtz-bench) ";
  if (s.rfind(head, 0) != 0 || s.empty() || s.back() != '\n') return false;
  const std::string rest = s.substr(head.size(), s.size() - head.size() - 1);
  const auto comma = rest.find(", commit ");
  if (comma == std::string::npos) return false;
  const std::string version = rest.substr(0, comma), commit = rest.substr(comma + 9);
  int dots = 0;
  bool digit_before = false;
  for (char c : version) {
    if (c == '.') {
      if (!digit_before) return false;
      ++dots;
      digit_before = false;
    } else if (std::isdigit(static_cast<unsigned char>(c))) {
      digit_before = true;
    } else {
      return false;
    }
  }
  if (dots != 2 || !digit_before) return false;
  if (commit == "unknown") return true;
  const std::string hash = commit.substr(0, 12);
  const std::string tail = commit.size() > 12 ? commit.substr(12) : "";
  return hash.size() == 12 && hash.find_first_not_of("0123456789abcdef") == std::string::npos &&
         (tail.empty() || tail == "-dirty");
}

TEST_F(Cli, VersionNamesTheCommit) {
  const auto r = bench("--version");
  ASSERT_EQ(r.exit_code, 0);
  EXPECT_TRUE(is_version_line(r.out)) << r.out;
  EXPECT_FALSE(is_version_line("bench (helmholtz-bench) 0.1, commit unknown\n"));
  EXPECT_FALSE(is_version_line("bench (helmholtz-bench) 0.1.0, commit 12345\n"));
}

TEST_F(Cli, AClosedOutputPipeNeverEndsARun) {
  // The terminal's reader went away (`bench run ... | head`): the run goes on, and says so.
  const auto r =
      bench("run " + quote(repo("recipes/quick.json")) + " --db bench.db 2>&1 | head -c 1", "");
  Query q(dir_ / "bench.db");
  EXPECT_EQ(q.text("SELECT status FROM runs WHERE id = 1"), "completed");
  EXPECT_EQ(q.text("SELECT count(*) FROM events WHERE kind = 'live-view'"), "1");
}

TEST_F(Cli, ARecipeTheSensorOrItsLinkCannotDoIsRefusedBeforeARunIsStored) {
  // The in-process sensor streams at 9600 baud, which carries ASCII up to 30 Hz.
  std::string recipe = slurp(repo("recipes/quick.json"));
  recipe.replace(recipe.find("\"rate_hz\": 10"), 13, "\"rate_hz\": 50");
  spit(dir_ / "fast.json", recipe);
  ASSERT_EQ(bench("check fast.json").exit_code, 0) << "fine for a 19200-baud link";
  const auto r = bench("run fast.json --db bench.db --quiet");
  EXPECT_EQ(r.exit_code, 2);
  EXPECT_NE(r.err.find("at 9600 baud carries at most 30 Hz in ascii"), std::string::npos) << r.err;
  Query q(dir_ / "bench.db");
  EXPECT_EQ(q.text("SELECT count(*) FROM runs"), "0");
}

// What an 80-column terminal holds after a run, scrollback and all: tmux draws the run's
// output as a terminal of that size would, its redraws and wraps included.
// A bad instrument URI is named where it was given: the option on the command line, the
// file's key otherwise. Nothing is stored either way.
TEST_F(Cli, ABadInstrumentUriIsNamedWhereItWasGiven) {
  const std::string recipe = quote(repo("recipes/quick.json"));
  const auto flag = bench("run " + recipe + " --coil modbus-tcp://x:1502 --mag sim2 --db b.db");
  EXPECT_EQ(flag.exit_code, 2) << flag.err;
  EXPECT_EQ(flag.err.rfind("bench: --mag: hmr2300 URI 'sim2': expected SCHEME://", 0), 0u)
      << flag.err;
  spit(dir_ / "bench.json", R"({"coil": "modbus-tcp://x:1502", "magnetometer": "sim2"})");
  const auto file = bench("run " + recipe + " --config bench.json --db b.db");
  EXPECT_EQ(file.exit_code, 2) << file.err;
  EXPECT_EQ(file.err.rfind("bench: bench.json: magnetometer: hmr2300 URI 'sim2'", 0), 0u)
      << file.err;
  EXPECT_FALSE(std::filesystem::exists(dir_ / "b.db"));
}

TEST_F(Cli, ARunOnAnEightyColumnTerminalStaysWithinItAndEndsWithItsVerdict) {
  if (shell("command -v tmux").exit_code != 0) GTEST_SKIP() << "needs tmux";
  const std::string server = "hb-" + dir_.filename().string();
  // Its own server, found from inside a tmux the tests may run in.
  const std::string tmux = "env -u TMUX tmux -L " + quote(server) + " -f /dev/null";
  // Paced so the progress line is redrawn many times; $COLUMNS unset: the terminal's own.
  const std::string run = "cd " + quote(dir_.string()) + " && env -u COLUMNS " +
                          quote(HB_BENCH_EXE) + " run " + quote(repo("recipes/quick.json")) +
                          " --db bench.db --yes --sim-speed 15; " + tmux +
                          " wait-for -S finished; sleep 60";
  ASSERT_EQ(shell(tmux + " new-session -d -x 80 -y 40 " + quote(run)).exit_code, 0);
  const auto waited = shell("timeout 120 " + tmux + " wait-for finished");
  const auto screen = shell(tmux + " capture-pane -p -J -S - -E -");
  shell(tmux + " kill-server");
  ASSERT_EQ(waited.exit_code, 0) << "the run did not finish";
  ASSERT_EQ(screen.exit_code, 0) << screen.err;
  const auto lines = lines_of(screen.out);
  ASSERT_GT(lines.size(), 20u) << screen.out;
  std::vector<std::string> bars;
  for (const auto& line : lines) {
    EXPECT_LE(columns_of(line), 80u) << line;
    if (line.find("%  step ") != std::string::npos) bars.push_back(line);
  }
  // Redrawn in place: one progress line is left, the last one drawn.
  ASSERT_EQ(bars.size(), 1u) << screen.out;
  EXPECT_NE(bars[0].find("100%  step 12/12"), std::string::npos) << bars[0];
  const auto pdf = std::filesystem::relative(report_of("reports", 1, ".pdf"), dir_).string();
  EXPECT_EQ(lines.back(), "RESULT: PASS  run 1  " + pdf) << screen.out;
  // Every column of the validation table under a header.
  EXPECT_NE(screen.out.find("(nT)  decision"), std::string::npos) << screen.out;
}

// Into a file or a pipe with $COLUMNS set, the lines keep to it.
TEST_F(Cli, ARunIntoAFileKeepsToColumns) {
  for (const std::size_t width : {80u, 64u}) {
    SCOPED_TRACE(width);
    const auto r = bench(
        "run " + quote(repo("recipes/quick.json")) + " --db " + std::to_string(width) + ".db --yes",
        "", "COLUMNS=" + std::to_string(width));
    ASSERT_EQ(r.exit_code, 0) << r.err;
    for (const auto& text : {r.out, r.err})
      for (const auto& line : lines_of(text)) EXPECT_LE(columns_of(line), width) << line;
    EXPECT_EQ(lines_of(r.out).back().rfind("RESULT: PASS  run 1", 0), 0u) << r.out;
  }
}

// Options every store-reading command shares come before the command too.
TEST_F(Cli, TheDatabaseMayBeNamedBeforeTheCommand) {
  ASSERT_EQ(
      bench("run " + quote(repo("recipes/quick.json")) + " --db x.db --yes --quiet").exit_code, 0);
  const auto after = bench("runs --db x.db");
  ASSERT_EQ(after.exit_code, 0) << after.err;
  for (const char* before : {"--db x.db runs", "--db=x.db runs"}) {
    const auto r = bench(before);
    EXPECT_EQ(r.exit_code, 0) << before << ": " << r.err;
    EXPECT_EQ(r.out, after.out) << before;
  }
  EXPECT_EQ(bench("--db x.db show 1").out, bench("show 1 --db x.db").out);
  // A command without the option says so rather than "arguments were not expected".
  const auto sim = bench("--db x.db sim");
  EXPECT_EQ(sim.exit_code, 2);
  EXPECT_EQ(sim.err, "bench: sim has no --db option\n");
}

// A PDF is not poured onto a terminal (a pseudo-terminal here, through util-linux's
// script): the command refuses and says how to get it; `--out -` and a pipe still get it.
TEST_F(Cli, ABinaryReportIsNotWrittenToATerminalUnlessAskedFor) {
  ASSERT_EQ(
      bench("run " + quote(repo("recipes/quick.json")) + " --db x.db --yes --quiet").exit_code, 0);
  auto on_terminal = [&](const std::string& args) {
    return shell("script -qec " + quote(quote(HB_BENCH_EXE) + " " + args) + " /dev/null");
  };
  const auto refused = on_terminal("report --run 1 --db x.db --format pdf");
  EXPECT_EQ(refused.exit_code, 2) << refused.out;
  EXPECT_NE(refused.out.find("bench: report: a pdf is binary and would garble the terminal: give "
                             "--out FILE, or --out - to write it to standard output anyway"),
            std::string::npos)
      << refused.out;
  EXPECT_EQ(refused.out.find("%PDF"), std::string::npos);
  const auto forced = on_terminal("report --run 1 --db x.db --format pdf --out -");
  EXPECT_EQ(forced.exit_code, 0);
  EXPECT_NE(forced.out.find("%PDF-"), std::string::npos);
  // Markdown on a terminal, and a PDF into a pipe, as before.
  EXPECT_EQ(on_terminal("report --run 1 --db x.db --format md").exit_code, 0);
  const auto piped = bench("report --run 1 --db x.db --format pdf");
  EXPECT_EQ(piped.exit_code, 0);
  EXPECT_EQ(piped.out.rfind("%PDF-", 0), 0u);
}

// The estimated lab time in seconds, and for more than a minute also as a person reads it.
TEST_F(Cli, CheckGivesTheLabTimeOnceForShortRecipesAndInMinutesForLongOnes) {
  const auto quick = bench("check " + quote(repo("recipes/quick.json")));
  EXPECT_NE(quick.out.find("estimated lab time 45 s; analysis"), std::string::npos) << quick.out;
  const auto paper = bench("check " + quote(repo("recipes/hmr2300-paper.json")));
  EXPECT_NE(paper.out.find("estimated lab time 1783 s (29m43s); analysis"), std::string::npos)
      << paper.out;
}

}  // namespace
}  // namespace hb::e2e
