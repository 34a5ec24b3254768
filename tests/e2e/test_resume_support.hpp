#pragma once
// For the crash, resume and safety tests: a `bench` process started without a shell (so a
// signal reaches bench itself), and plain read-only queries of its file.
#include <fcntl.h>
#include <signal.h>
#include <sqlite3.h>
#include <sys/wait.h>
#include <unistd.h>

#include <chrono>
#include <stdexcept>
#include <thread>
#include <vector>

#include "e2e_support.hpp"

namespace hb::e2e {

namespace fs = std::filesystem;

// Plain queries that only read, as a technician's sqlite3 would make them. Opened read-write
// like sqlite3 does: after a kill the WAL index may need rebuilding, which a read-only
// connection cannot do.
class Query {
 public:
  explicit Query(const fs::path& db) {
    if (sqlite3_open_v2(db.c_str(), &h_, SQLITE_OPEN_READWRITE, nullptr) != SQLITE_OK)
      throw std::runtime_error("cannot open " + db.string());
  }
  Query(const Query&) = delete;
  Query& operator=(const Query&) = delete;
  ~Query() { sqlite3_close_v2(h_); }
  std::vector<std::vector<std::string>> rows(const std::string& sql) {
    sqlite3_stmt* st = nullptr;
    if (sqlite3_prepare_v2(h_, sql.c_str(), -1, &st, nullptr) != SQLITE_OK)
      throw std::runtime_error(sql + ": " + sqlite3_errmsg(h_));
    std::vector<std::vector<std::string>> out;
    while (sqlite3_step(st) == SQLITE_ROW) {
      std::vector<std::string> row;
      for (int c = 0; c < sqlite3_column_count(st); ++c) {
        const auto* t = sqlite3_column_text(st, c);
        row.emplace_back(t ? reinterpret_cast<const char*>(t) : "");
      }
      out.push_back(std::move(row));
    }
    sqlite3_finalize(st);
    return out;
  }
  std::string text(const std::string& sql) {
    const auto r = rows(sql);
    return r.empty() || r[0].empty() ? "" : r[0][0];
  }

 private:
  sqlite3* h_ = nullptr;
};

class ProcessTest : public BenchTest {
 protected:
  // Starts `bench ARGS...` in the test folder, stdout and stderr to files.
  pid_t spawn(const std::vector<std::string>& args, const fs::path& out, const fs::path& err) {
    const pid_t pid = fork();
    if (pid == 0) {
      if (chdir(dir_.c_str()) != 0) _exit(127);
      const int in = open("/dev/null", O_RDONLY);
      const int o = open(out.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0644);
      const int e = open(err.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0644);
      if (in < 0 || o < 0 || e < 0) _exit(127);
      dup2(in, 0);
      dup2(o, 1);
      dup2(e, 2);
      std::vector<std::string> words{HB_BENCH_EXE};
      words.insert(words.end(), args.begin(), args.end());
      std::vector<char*> argv;
      for (auto& w : words) argv.push_back(w.data());
      argv.push_back(nullptr);
      execv(HB_BENCH_EXE, argv.data());
      _exit(127);
    }
    return pid;
  }

  // Waits until `file` holds `text` or the process ended; false when it ended first.
  static bool wait_for_text(pid_t pid, const fs::path& file, const std::string& text) {
    // A guard against a hang, not a speed requirement.
    const auto give_up = std::chrono::steady_clock::now() + std::chrono::seconds(60);
    while (std::chrono::steady_clock::now() < give_up) {
      if (slurp(file).find(text) != std::string::npos) return true;
      int status = 0;
      if (waitpid(pid, &status, WNOHANG) == pid) return false;
      std::this_thread::sleep_for(std::chrono::milliseconds(1));
    }
    ADD_FAILURE() << "bench never wrote '" << text << "'";
    return false;
  }

  // Waits for the process: its exit status, or -N when signal N ended it.
  static int wait_exit(pid_t pid) {
    int status = 0;
    if (waitpid(pid, &status, 0) != pid) return -1000;
    return WIFEXITED(status) ? WEXITSTATUS(status) : -WTERMSIG(status);
  }

  // Kills a run with SIGKILL once its file holds `min_steps` completed steps.
  static void kill_after_steps(pid_t pid, const fs::path& db, int min_steps) {
    const auto give_up = std::chrono::steady_clock::now() + std::chrono::seconds(60);
    while (std::chrono::steady_clock::now() < give_up) {
      if (fs::exists(db)) {
        try {
          if (std::stoi("0" + Query(db).text("SELECT count(*) FROM steps WHERE status = "
                                             "'completed'")) >= min_steps)
            break;
        } catch (const std::runtime_error&) {
          // not a bench store yet
        }
      }
      std::this_thread::sleep_for(std::chrono::milliseconds(2));
    }
    kill(pid, SIGKILL);
    EXPECT_EQ(wait_exit(pid), -SIGKILL);
  }
};

}  // namespace hb::e2e
