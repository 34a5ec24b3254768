#pragma once
// Helpers for end-to-end tests: run the real `bench` program in a fresh folder and read what
// it stored.
#include <gtest/gtest.h>

#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <random>
#include <sstream>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

namespace hb::e2e {

struct Result {
  int exit_code = -1;
  std::string out;
  std::string err;
};

inline std::string slurp(const std::filesystem::path& p) {
  std::ifstream in(p, std::ios::binary);
  std::ostringstream os;
  os << in.rdbuf();
  return os.str();
}

inline void spit(const std::filesystem::path& p, const std::string& text) {
  std::filesystem::create_directories(p.parent_path());
  std::ofstream(p, std::ios::binary) << text;
}

inline std::string quote(const std::string& s) {
  std::string q = "'";
  for (char c : s) q += c == '\'' ? std::string("'\\''") : std::string(1, c);
  return q + "'";
}

// The columns a line takes on a terminal: its UTF-8 code points ("σ" takes one).
inline std::size_t columns_of(const std::string& line) {
  std::size_t n = 0;
  for (char c : line) n += (static_cast<unsigned char>(c) & 0xC0) != 0x80 ? 1 : 0;
  return n;
}

// The lines of `text`, without the blank ones at its end (a terminal's empty rows).
inline std::vector<std::string> lines_of(const std::string& text) {
  std::vector<std::string> lines;
  std::istringstream in(text);
  for (std::string line; std::getline(in, line);) lines.push_back(line);
  while (!lines.empty() && lines.back().find_first_not_of(' ') == std::string::npos)
    lines.pop_back();
  return lines;
}

// A temporary working folder per test, removed afterwards.
class BenchTest : public ::testing::Test {
 protected:
  void SetUp() override {
    std::random_device rd;
    dir_ = std::filesystem::temp_directory_path() /
           ("hb-e2e-" + std::to_string(rd()) + "-" + std::to_string(rd()));
    std::filesystem::create_directories(dir_);
  }
  void TearDown() override {
    if (!HasFailure()) std::filesystem::remove_all(dir_);
  }

  // Runs `bench ARGS` in the test folder; ARGS are shell words already quoted as needed.
  // `env` is prefixed as shell assignments ("BENCH_DB=x.db").
  Result bench(const std::string& args, const std::string& stdin_text = "",
               const std::string& env = "") const {
    return shell(env + " " + quote(HB_BENCH_EXE) + " " + args, stdin_text);
  }

  // Runs the shell command `command` in the test folder, its output captured.
  Result shell(const std::string& command, const std::string& stdin_text = "") const {
    const auto out = dir_ / "stdout.txt", err = dir_ / "stderr.txt", in = dir_ / "stdin.txt";
    spit(in, stdin_text);
    // $COLUMNS from the shell that runs the tests would change the layout of what they read.
    const std::string cmd = "cd " + quote(dir_.string()) + " && unset COLUMNS && " + command +
                            " <" + quote(in.string()) + " >" + quote(out.string()) + " 2>" +
                            quote(err.string());
    const int status = std::system(cmd.c_str());
    Result r;
    r.exit_code = WIFEXITED(status) ? WEXITSTATUS(status) : -1;
    r.out = slurp(out);
    r.err = slurp(err);
    return r;
  }

  static std::string repo(const std::string& rel) { return std::string(HB_SOURCE_DIR) + "/" + rel; }

  // The report file of run `run_id` written under `folder` (relative to the test folder), in
  // the format `ext`: found by the run id its JSON document names.
  std::filesystem::path report_of(const std::string& folder, long long run_id,
                                  const std::string& ext = ".json") const {
    const auto root = dir_ / folder;
    if (!std::filesystem::exists(root)) return root / "(no report folder)";
    for (const auto& e : std::filesystem::recursive_directory_iterator(root)) {
      if (e.path().extension() != ".json") continue;
      const auto doc = nlohmann::json::parse(slurp(e.path()), nullptr, false);
      if (doc.is_object() && doc.contains("run") && doc["run"].value("id", -1LL) == run_id)
        return e.path().parent_path() / (e.path().stem().string() + ext);
    }
    return root / "(no report of that run)";
  }
  std::filesystem::path dir_;
};

}  // namespace hb::e2e
