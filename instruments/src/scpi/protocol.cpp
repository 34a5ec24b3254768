#include "hb/scpi/protocol.hpp"

#include <cctype>
#include <charconv>
#include <cmath>
#include <cstdio>

namespace hb::scpi {

namespace {

std::string_view trim(std::string_view s) {
  while (!s.empty() && std::isspace(static_cast<unsigned char>(s.front()))) s.remove_prefix(1);
  while (!s.empty() && std::isspace(static_cast<unsigned char>(s.back()))) s.remove_suffix(1);
  return s;
}

std::vector<std::string_view> split(std::string_view s, char sep) {
  std::vector<std::string_view> out;
  std::size_t start = 0;
  for (;;) {
    const auto at = s.find(sep, start);
    out.push_back(s.substr(start, at == std::string_view::npos ? at : at - start));
    if (at == std::string_view::npos) return out;
    start = at + 1;
  }
}

std::string upper(std::string_view s) {
  std::string out(s);
  for (char& c : out) c = static_cast<char>(std::toupper(static_cast<unsigned char>(c)));
  return out;
}

struct Node {
  std::string long_form, short_form;  // upper case
  bool optional = false;
};

std::vector<Node> pattern_nodes(std::string_view pattern) {
  std::vector<Node> nodes;
  bool optional = false;
  std::string current;
  const auto flush = [&] {
    if (current.empty()) return;
    Node n;
    n.optional = optional;
    n.long_form = upper(current);
    for (char c : current)
      if (std::isupper(static_cast<unsigned char>(c)) ||
          std::isdigit(static_cast<unsigned char>(c)))
        n.short_form += c;
    if (n.short_form.empty()) n.short_form = n.long_form;
    nodes.push_back(std::move(n));
    current.clear();
  };
  for (char c : pattern) {
    if (c == '[') {
      flush();
      optional = true;
    } else if (c == ']') {
      flush();
      optional = false;
    } else if (c == ':') {
      flush();
    } else {
      current += c;
    }
  }
  flush();
  return nodes;
}

bool node_matches(const std::string& given, const Node& n) {
  return given == n.long_form || given == n.short_form;
}

bool match_from(const std::vector<std::string>& given, std::size_t gi,
                const std::vector<Node>& nodes, std::size_t ni) {
  if (ni == nodes.size()) return gi == given.size();
  if (gi < given.size() && node_matches(given[gi], nodes[ni]) &&
      match_from(given, gi + 1, nodes, ni + 1))
    return true;
  return nodes[ni].optional && match_from(given, gi, nodes, ni + 1);
}

}  // namespace

std::optional<ErrorEntry> parse_error_entry(std::string_view reply) {
  reply = trim(reply);
  const auto comma = reply.find(',');
  if (comma == std::string_view::npos) return std::nullopt;
  const std::string_view code_text = trim(reply.substr(0, comma));
  ErrorEntry e;
  const char* first = code_text.data();
  if (!code_text.empty() && *first == '+') ++first;
  const auto [ptr, ec] = std::from_chars(first, code_text.data() + code_text.size(), e.code);
  if (ec != std::errc{} || ptr != code_text.data() + code_text.size() || first == ptr)
    return std::nullopt;
  std::string_view text = trim(reply.substr(comma + 1));
  if (text.size() >= 2 && text.front() == '"' && text.back() == '"')
    text = text.substr(1, text.size() - 2);
  e.message = std::string(text);
  return e;
}

std::string format_error_entry(const ErrorEntry& e) {
  return std::to_string(e.code) + ",\"" + e.message + "\"";
}

std::optional<Idn> parse_idn(std::string_view reply) {
  const auto fields = split(trim(reply), ',');
  if (fields.size() != 4) return std::nullopt;
  Idn idn{std::string(trim(fields[0])), std::string(trim(fields[1])), std::string(trim(fields[2])),
          std::string(trim(fields[3]))};
  if (idn.maker.empty() || idn.model.empty()) return std::nullopt;
  return idn;
}

std::string format_idn(const Idn& idn) {
  return idn.maker + "," + idn.model + "," + idn.serial + "," + idn.firmware;
}

std::optional<double> parse_number(std::string_view text) {
  text = trim(text);
  if (!text.empty() && text.front() == '+') text.remove_prefix(1);
  if (text.empty()) return std::nullopt;
  double value = 0.0;
  const auto [ptr, ec] = std::from_chars(text.data(), text.data() + text.size(), value);
  if (ec != std::errc{} || ptr != text.data() + text.size() || !std::isfinite(value))
    return std::nullopt;
  return value;
}

std::optional<bool> parse_bool(std::string_view text) {
  const std::string t = upper(trim(text));
  if (t == "1" || t == "ON") return true;
  if (t == "0" || t == "OFF") return false;
  return std::nullopt;
}

std::optional<std::vector<double>> parse_numbers(std::string_view text) {
  std::vector<double> out;
  for (const std::string_view field : split(text, ',')) {
    const auto v = parse_number(field);
    if (!v) return std::nullopt;
    out.push_back(*v);
  }
  return out;
}

std::string format_number(double value) {
  char buf[40];
  std::snprintf(buf, sizeof buf, "%.17g", value);
  return buf;
}

std::vector<Command> parse_program_message(std::string_view line) {
  std::vector<Command> out;
  for (std::string_view part : split(line, ';')) {
    part = trim(part);
    if (part.empty()) continue;
    Command c;
    const auto blank = part.find_first_of(" \t");
    std::string_view header = part.substr(0, blank);
    if (blank != std::string_view::npos) {
      for (const std::string_view arg : split(trim(part.substr(blank)), ','))
        c.args.emplace_back(trim(arg));
    }
    if (!header.empty() && header.back() == '?') {
      c.query = true;
      header.remove_suffix(1);
    }
    if (!header.empty() && header.front() == ':') header.remove_prefix(1);
    c.header = std::string(header);
    out.push_back(std::move(c));
  }
  return out;
}

bool header_matches(std::string_view header, std::string_view pattern) {
  if (!header.empty() && header.front() == ':') header.remove_prefix(1);
  if (!header.empty() && header.front() == '*') return upper(header) == upper(pattern);
  std::vector<std::string> given;
  for (const std::string_view n : split(header, ':')) given.push_back(upper(n));
  return match_from(given, 0, pattern_nodes(pattern), 0);
}

}  // namespace hb::scpi
