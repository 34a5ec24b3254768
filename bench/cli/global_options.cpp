#include "global_options.hpp"

#include <string_view>

namespace hb::cli {
namespace {

// The shared option `word` gives ("--db" for "--db" and "--db=x.db"), or "".
std::string_view shared_option(const std::string& word) {
  for (const std::string_view name : {std::string_view("--db"), std::string_view("--config")})
    if (word == name || (word.size() > name.size() && word.compare(0, name.size(), name) == 0 &&
                         word[name.size()] == '='))
      return name;
  return {};
}

}  // namespace

std::vector<std::string> hoist_global_options(CLI::App& app, int argc, const char* const* argv,
                                              std::string& error) {
  std::vector<std::string> words(argv, argv + argc);
  std::vector<std::string> hoisted;
  std::vector<std::string_view> names;
  std::size_t i = 1;
  while (i < words.size()) {
    const std::string_view name = shared_option(words[i]);
    const bool value_follows = words[i] == name;
    if (name.empty() || (value_follows && i + 1 >= words.size())) break;
    names.push_back(name);
    hoisted.push_back(words[i++]);
    if (value_follows) hoisted.push_back(words[i++]);
  }
  if (hoisted.empty() || i >= words.size()) return words;
  CLI::App* command = nullptr;
  for (CLI::App* c : app.get_subcommands([](CLI::App*) { return true; }))
    if (c->check_name(words[i])) command = c;
  if (command == nullptr) return words;  // an unknown command: the parser names the nearest
  for (const auto name : names)
    if (command->get_option_no_throw(std::string(name)) == nullptr) {
      error = words[i] + " has no " + std::string(name) + " option";
      return words;
    }
  std::vector<std::string> out{words[0], words[i]};
  out.insert(out.end(), hoisted.begin(), hoisted.end());
  out.insert(out.end(), words.begin() + static_cast<std::ptrdiff_t>(i) + 1, words.end());
  return out;
}

}  // namespace hb::cli
