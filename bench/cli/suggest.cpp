#include "suggest.hpp"

#include <algorithm>

namespace hb::cli {

namespace {

// Edits between two words, an adjacent swap ("rnu" for "run") counting as one.
std::size_t edit_distance(const std::string& a, const std::string& b) {
  std::vector<std::vector<std::size_t>> d(a.size() + 1, std::vector<std::size_t>(b.size() + 1));
  for (std::size_t i = 0; i <= a.size(); ++i) d[i][0] = i;
  for (std::size_t j = 0; j <= b.size(); ++j) d[0][j] = j;
  for (std::size_t i = 1; i <= a.size(); ++i)
    for (std::size_t j = 1; j <= b.size(); ++j) {
      d[i][j] = std::min(
          {d[i - 1][j] + 1, d[i][j - 1] + 1, d[i - 1][j - 1] + (a[i - 1] == b[j - 1] ? 0 : 1)});
      if (i > 1 && j > 1 && a[i - 1] == b[j - 2] && a[i - 2] == b[j - 1])
        d[i][j] = std::min(d[i][j], d[i - 2][j - 2] + 1);
    }
  return d[a.size()][b.size()];
}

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

std::string nearest(const std::string& word, const std::vector<std::string>& candidates) {
  std::string best;
  std::size_t best_d = std::string::npos;
  for (const auto& c : candidates) {
    const std::size_t d = edit_distance(word, c);
    if (d < best_d) best = c, best_d = d;
  }
  // A typo is a slip of a character or two, not another word.
  const std::size_t allowed = std::max<std::size_t>(1, std::min<std::size_t>(3, word.size() / 3));
  return best_d <= allowed ? best : "";
}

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
