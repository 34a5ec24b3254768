#pragma once
// Parse errors in the program's own voice: what is wrong, in which command, and the nearest
// option or command when the given one is unknown ("did you mean --serial?").
#include <string>

#include <CLI/CLI.hpp>

namespace hb::cli {

std::string parse_error_message(CLI::App& app, const CLI::ParseError& e, int argc,
                                const char* const* argv);
std::string unknown_command_message(CLI::App& app, const std::string& name);

// The candidate nearest to `word` by edit distance, or "" when none is near enough to be a
// likely typo.
std::string nearest(const std::string& word, const std::vector<std::string>& candidates);

}  // namespace hb::cli
