#pragma once
// Options every store-reading command shares may come before the command as well as after
// it: `bench --db x.db runs` is `bench runs --db x.db`.
#include <string>
#include <vector>

#include <CLI/CLI.hpp>

namespace hb::cli {

// The command line with the leading --db and --config (each "--opt VALUE" or "--opt=VALUE")
// moved after the command's name, when that command has the option. A command without it
// keeps them where they are, and `error` says so ("sim has no --db option"); the rest is
// left to the parser.
std::vector<std::string> hoist_global_options(CLI::App& app, int argc, const char* const* argv,
                                              std::string& error);

}  // namespace hb::cli
