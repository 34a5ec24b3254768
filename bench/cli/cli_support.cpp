#include <unistd.h>

#include <atomic>
#include <csignal>
#include <iostream>

#include "cli.hpp"

namespace hb::cli {

namespace {

std::atomic<bool> g_stop{false};
std::atomic<int> g_signals{0};

extern "C" void on_signal(int) {
  g_stop.store(true);
  if (g_signals.fetch_add(1) > 0) {
    static const char msg[] = "\nbench: stopping safely (field to zero, output off)...\n";
    [[maybe_unused]] auto n = write(2, msg, sizeof msg - 1);
  }
}

}  // namespace

CLI::Option* add_db_option(CLI::App& command, std::string& db) {
  db = "bench.db";
  return command.add_option("--db", db, "SQLite database")
      ->envname("BENCH_DB")
      ->capture_default_str();
}

int exit_status(app::Verdict verdict) {
  switch (verdict) {
    case app::Verdict::passed:
      return kPassed;
    case app::Verdict::validation_failed:
      return kValidationFailed;
    case app::Verdict::not_completed:
      return kFault;
    case app::Verdict::saturated:
      return kSaturated;
  }
  return kFault;
}

void install_stop_handlers() {
  struct sigaction sa {};
  sa.sa_handler = on_signal;
  sigemptyset(&sa.sa_mask);
  sigaction(SIGINT, &sa, nullptr);
  sigaction(SIGTERM, &sa, nullptr);
  sigaction(SIGHUP, &sa, nullptr);  // the terminal closed: the bench must still end safe
  struct sigaction ignore {};
  ignore.sa_handler = SIG_IGN;
  sigemptyset(&ignore.sa_mask);
  sigaction(SIGPIPE, &ignore, nullptr);
}

const std::atomic<bool>& stop_requested() { return g_stop; }

void notice(const std::string& line) { std::cerr << "bench: " << line << "\n"; }

}  // namespace hb::cli
