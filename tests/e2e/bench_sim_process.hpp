#pragma once
// `bench sim` as a child process for end-to-end tests: its "ready ..." line gives the
// endpoints; the destructor (or stop()) ends it with SIGTERM, as a technician would.
#include <fcntl.h>
#include <signal.h>
#include <spawn.h>
#include <sys/wait.h>
#include <unistd.h>

#include <chrono>
#include <filesystem>
#include <stdexcept>
#include <string>
#include <thread>
#include <vector>

extern char** environ;

namespace hb::e2e {

class SimProcess {
 public:
  // `extra` goes after the fixed arguments ("--chamber-listen", "127.0.0.1:0").
  SimProcess(const std::filesystem::path& dir, const std::string& config_path,
             const std::vector<std::string>& extra = {}) {
    link_ = (dir / "hmr2300.pty").string();
    int fds[2];
    if (pipe(fds) != 0) throw std::runtime_error("pipe");
    posix_spawn_file_actions_t actions;
    posix_spawn_file_actions_init(&actions);
    posix_spawn_file_actions_adddup2(&actions, fds[1], 1);
    posix_spawn_file_actions_addclose(&actions, fds[0]);
    std::vector<std::string> args = {HB_BENCH_EXE,     "sim", "--coil-listen", "127.0.0.1:0",
                                     "--hmr2300-link", link_, "--config",      config_path};
    args.insert(args.end(), extra.begin(), extra.end());
    std::vector<char*> argv;
    for (auto& a : args) argv.push_back(a.data());
    argv.push_back(nullptr);
    if (posix_spawn(&pid_, HB_BENCH_EXE, &actions, nullptr, argv.data(), environ) != 0)
      throw std::runtime_error("spawn bench sim");
    posix_spawn_file_actions_destroy(&actions);
    close(fds[1]);
    // The ready line comes once both servers listen; a bounded wait for it.
    std::string line;
    char c;
    const auto deadline = std::chrono::steady_clock::now() + std::chrono::seconds(10);
    fcntl(fds[0], F_SETFL, O_NONBLOCK);
    while (std::chrono::steady_clock::now() < deadline && line.find('\n') == std::string::npos) {
      const auto n = read(fds[0], &c, 1);
      if (n == 1)
        line += c;
      else
        std::this_thread::sleep_for(std::chrono::milliseconds(5));
    }
    close(fds[0]);
    ready_ = line;
    const auto p = line.find("coil=");
    if (line.rfind("ready ", 0) != 0 || p == std::string::npos)
      throw std::runtime_error("bench sim did not get ready: '" + line + "'");
    coil_uri_ = line.substr(p + 5, line.find(' ', p) - p - 5);
    if (const auto c = line.find("chamber="); c != std::string::npos)
      chamber_uri_ = line.substr(c + 8, line.find(' ', c) - c - 8);
  }
  ~SimProcess() { stop(); }

  // SIGTERM and wait: the simulator must exit cleanly and remove its link.
  int stop() {
    if (pid_ <= 0) return exit_code_;
    kill(pid_, SIGTERM);
    int status = 0;
    waitpid(pid_, &status, 0);
    pid_ = -1;
    exit_code_ = WIFEXITED(status) ? WEXITSTATUS(status) : -1;
    return exit_code_;
  }
  const std::string& coil_uri() const { return coil_uri_; }
  const std::string& chamber_uri() const { return chamber_uri_; }  // "-" when not served
  std::string mag_uri() const { return "hmr2300://" + link_ + "?baud=9600&id=00"; }
  const std::string& link() const { return link_; }
  const std::string& ready_line() const { return ready_; }
  // The number of scheduled faults the simulator announced ("faults=N"), -1 if none said.
  int faults() const {
    const auto p = ready_.find("faults=");
    return p == std::string::npos ? -1 : std::stoi(ready_.substr(p + 7));
  }

 private:
  pid_t pid_ = -1;
  int exit_code_ = -1;
  std::string link_, coil_uri_, chamber_uri_, ready_;
};

}  // namespace hb::e2e
