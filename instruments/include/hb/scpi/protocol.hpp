#pragma once
// The SCPI text layer shared by the drivers and the simulators' servers
// (docs/protocols/scpi-supply.md, docs/protocols/reference-magnetometer.md): program messages
// ended by "\n", header matching with short and long forms, and the reply formats of IEEE
// 488.2 (numbers, booleans, *IDN?, the error queue). Pure functions, no transport.
#include <optional>
#include <string>
#include <string_view>
#include <vector>

namespace hb::scpi {

inline constexpr char kTerminator = '\n';
// A device's longest line we accept, either side: longer input is garbage, not a reply.
inline constexpr std::size_t kMaxLine = 4096;

// One entry of the error queue: `-113,"Undefined header"`. Code 0 is "No error".
struct ErrorEntry {
  int code = 0;
  std::string message;
  bool is_error() const { return code != 0; }
};
// nullopt when `reply` is not `<int>,"<text>"` (quotes optional, as some devices omit them).
std::optional<ErrorEntry> parse_error_entry(std::string_view reply);
std::string format_error_entry(const ErrorEntry& e);  // `-113,"Undefined header"`

// *IDN?: `maker,model,serial,firmware`.
struct Idn {
  std::string maker, model, serial, firmware;
};
std::optional<Idn> parse_idn(std::string_view reply);
std::string format_idn(const Idn& idn);

// NR1/NR2/NR3 ("1", "-0.25", "+1.500E-03"), finite only. Surrounding blanks are allowed.
std::optional<double> parse_number(std::string_view text);
// "1", "0", "ON", "OFF" (any case).
std::optional<bool> parse_bool(std::string_view text);
// "a,b,c" of numbers; nullopt if any is not one.
std::optional<std::vector<double>> parse_numbers(std::string_view text);
// Enough digits that a value read back is the value written (float64: 17 significant).
std::string format_number(double value);

// One command of a program message: "SOUR:CURR 1.5" is header "SOUR:CURR", argument "1.5";
// "MEAS:CURR?" is header "MEAS:CURR" with query set. Common commands keep their "*".
struct Command {
  std::string header;
  bool query = false;
  std::vector<std::string> args;  // split at commas, blanks trimmed
};
// Splits a line at ';' into commands. A header after the first that has no leading ':' or '*'
// is taken from the root (this subset has no path memory of IEEE 488.2 §7.6.1).
std::vector<Command> parse_program_message(std::string_view line);

// Whether `header` ("sour:curr", "CURRENT", ":MEAS:CURR") is an instance of `pattern`
// ("[SOURce:]CURRent"): per node the short form (the capitals) or the whole long form, any
// case; nodes in brackets may be left out.
bool header_matches(std::string_view header, std::string_view pattern);

}  // namespace hb::scpi
