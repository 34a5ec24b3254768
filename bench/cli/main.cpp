// bench: the helmholtz-bench command-line program.
#include <malloc.h>

#include <CLI/CLI.hpp>
#include <cstdio>
#include <exception>
#include <iostream>
#include <string>
#include <vector>

#include "cli.hpp"
#include "global_options.hpp"
#include "hb/common/errors.hpp"
#include "hb/common/version.hpp"
#include "suggest.hpp"

namespace {

using namespace hb::cli;

// `bench help [COMMAND]`: the same text as `bench [COMMAND] --help`.
int help(CLI::App& app, const std::string& name) {
  if (name.empty()) {
    // Not app.help(): that would describe the selected subcommand, `help` itself.
    std::cout << app.get_formatter()->make_help(&app, app.get_name(), CLI::AppFormatMode::Normal);
    return kPassed;
  }
  for (CLI::App* sub : app.get_subcommands({}))
    if (sub->get_name() == name) {
      std::cout << sub->help(app.get_name());
      return kPassed;
    }
  throw UsageError(unknown_command_message(app, name));
}

}  // namespace

int main(int argc, char** argv) {
  // A run allocates and frees buffers of tens to hundreds of kB over and over (a report's
  // figures and pages, SQLite's caches, a dwell's samples). glibc gives such blocks back to
  // the kernel when they are freed and takes fresh zeroed pages for the next: every one a page
  // fault, a third of a simulated run's time. Kept in the heap instead, up to these sizes.
  mallopt(M_MMAP_THRESHOLD, 32 << 20);
  mallopt(M_TRIM_THRESHOLD, 64 << 20);
  CLI::App app{"helmholtz-bench: automated magnetometer calibration on a Helmholtz-coil bench",
               "bench"};
  app.require_subcommand(1);
  app.set_version_flag("--version", hb::common::version_text());
  app.footer(
      "Exit status: 0 passed (or conditional pass), 1 validation failed (or conditional fail), 2 "
      "bad input or usage, 3 instrument "
      "fault, abort or central store failure, 4 sensor saturated.\nbench help COMMAND (or bench "
      "COMMAND --help) tells "
      "more.");

  Commands commands;
  add_run_commands(app, commands);
  add_store_commands(app, commands);
  add_sim_command(app, commands);
  add_safe_command(app, commands);
  add_serve_command(app, commands);
  add_sync_command(app, commands);
  add_quality_commands(app, commands);
  auto help_topic = std::make_shared<std::string>();
  auto* c_help = app.add_subcommand("help", "Show the help of bench or of one command");
  c_help->add_option("command", *help_topic, "A command");
  commands.push_back({c_help, [&app, help_topic] { return help(app, *help_topic); }});

  // `bench --db x.db runs` as well as `bench runs --db x.db`.
  std::string hoist_error;
  std::vector<std::string> words = hoist_global_options(app, argc, argv, hoist_error);
  if (!hoist_error.empty()) {
    std::cerr << "bench: " << hoist_error << "\n";
    return kBadInput;
  }
  std::vector<char*> args;
  for (auto& w : words) args.push_back(w.data());
  args.push_back(nullptr);
  argc = static_cast<int>(words.size());
  argv = args.data();
  try {
    app.parse(argc, argv);
  } catch (const CLI::CallForHelp& e) {
    return app.exit(e);
  } catch (const CLI::CallForAllHelp& e) {
    return app.exit(e);
  } catch (const CLI::CallForVersion& e) {
    return app.exit(e);
  } catch (const CLI::ParseError& e) {
    std::cerr << "bench: " << parse_error_message(app, e, argc, argv) << "\n";
    return kBadInput;
  }

  try {
    for (const auto& c : commands)
      if (c.app->parsed()) return c.run();
  } catch (const UsageError& e) {
    std::cerr << "bench: " << e.what() << "\n";
    return kBadInput;
  } catch (const hb::common::InputError& e) {
    std::cerr << "bench: " << e.what() << "\n";
    return kBadInput;
  } catch (const std::exception& e) {
    std::cerr << "bench: " << e.what() << "\n";
    return kFault;
  }
  return kBadInput;
}
