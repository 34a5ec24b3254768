#pragma once
// Parse errors in the program's own voice: what is wrong, in which command, and the nearest
// option or command when the given one is unknown ("did you mean --serial?"), by
// common::nearest.
#include <string>

#include <CLI/CLI.hpp>

namespace hb::cli {

std::string parse_error_message(CLI::App& app, const CLI::ParseError& e, int argc,
                                const char* const* argv);
std::string unknown_command_message(CLI::App& app, const std::string& name);

}  // namespace hb::cli
