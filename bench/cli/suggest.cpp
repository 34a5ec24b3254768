#include "suggest.hpp"

#include <algorithm>

#include "hb/common/text.hpp"

namespace hb::cli {

using common::nearest;

namespace {

std::vector<std::string> command_names(CLI::App& app) {
  std::vector<std::string> names;
  for (CLI::App* sub : app.get_subcommands({})) names.push_back(sub->get_name());
  return names;
}

std::vector<std::string> option_names(const CLI::App& command) {
  std::vector<std::string> names;
  for (const CLI::Option* o : command.get_options()) {
    for (const auto& l : o->get_lnames()) names.push_back("--" + l);
    for (const auto& s : o->get_snames()) names.push_back("-" + s);
  }
  return names;
}

std::string joined(const std::vector<std::string>& names) {
  std::string s;
  for (const auto& n : names) s += (s.empty() ? "" : ", ") + n;
  return s;
}

// The command the error is about: the last one given, or none.
CLI::App* context(CLI::App& app) {
  CLI::App* c = nullptr;
  for (CLI::App* sub : app.get_subcommands()) c = sub;
  return c;
}

}  // namespace

std::string unknown_command_message(CLI::App& app, const std::string& name) {
  const auto names = command_names(app);
  const std::string guess = nearest(name, names);
  return "unknown command '" + name + "'" +
         (guess.empty() ? " (commands: " + joined(names) + ")" : " (did you mean " + guess + "?)");
}

std::string parse_error_message(CLI::App& app, const CLI::ParseError& e, int argc,
                                const char* const* argv) {
  CLI::App* command = context(app);
  const std::string name = command ? "bench " + command->get_name() : "bench";
  const std::string see = "; see '" + name + " --help'";
  if (!command) {
    // The first word that is not an option is the command.
    for (int i = 1; i < argc; ++i) {
      const std::string arg = argv[i];
      if (!arg.empty() && arg[0] != '-') return unknown_command_message(app, arg);
    }
    return "no command given (commands: " + joined(command_names(app)) + "); see 'bench --help'";
  }
  if (dynamic_cast<const CLI::ExtrasError*>(&e) != nullptr) {
    const auto known = option_names(*command);
    for (int i = 1; i < argc; ++i) {
      std::string arg = argv[i];
      if (arg.size() < 2 || arg[0] != '-') continue;
      arg = arg.substr(0, arg.find('='));
      if (std::find(known.begin(), known.end(), arg) != known.end() || arg == "--help") continue;
      const std::string guess = nearest(arg, known);
      return command->get_name() + ": unknown option '" + arg + "'" +
             (guess.empty() ? "" : " (did you mean " + guess + "?)") + see;
    }
  }
  return command->get_name() + ": " + e.what() + see;
}

}  // namespace hb::cli
