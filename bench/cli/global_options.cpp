#include "global_options.hpp"

#include <array>
#include <string_view>

namespace hb::cli {

std::vector<std::string> hoist_global_options(CLI::App& app, int argc, const char* const* argv,
                                              std::string& error) {
  static constexpr std::array<std::string_view, 2> kShared{"--db", "--config"};
  std::vector<std::string> words(argv, argv + argc);
  std::vector<std::string> hoisted;
  std::size_t i = 1;
  while (i < words.size()) {
    const std::string& w = words[i];
    bool matched = false;
    for (const auto name : kShared) {
      if (w == name && i + 1 < words.size()) {
        hoisted.insert(hoisted.end(), {w, words[i + 1]});
        i += 2;
        matched = true;
      } else if (w.rfind(std::string(name) + "=", 0) == 0) {
        hoisted.push_back(w);
        i += 1;
        matched = true;
      }
      if (matched) break;
    }
    if (!matched) break;
  }
  if (hoisted.empty() || i >= words.size()) return words;
  CLI::App* command = nullptr;
  for (CLI::App* c : app.get_subcommands([](CLI::App*) { return true; }))
    if (c->check_name(words[i])) command = c;
  if (command == nullptr) return words;  // an unknown command: the parser names the nearest
  for (std::size_t k = 0; k < hoisted.size(); ++k) {
    const std::string name = hoisted[k].substr(0, hoisted[k].find('='));
    if (hoisted[k] == name) ++k;  // its value follows
    if (command->get_option_no_throw(name) == nullptr) {
      error = words[i] + " has no " + name + " option";
      return words;
    }
  }
  std::vector<std::string> out{words[0], words[i]};
  out.insert(out.end(), hoisted.begin(), hoisted.end());
  out.insert(out.end(), words.begin() + static_cast<std::ptrdiff_t>(i) + 1, words.end());
  return out;
}

}  // namespace hb::cli
