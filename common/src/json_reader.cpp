#include "hb/common/json_reader.hpp"

#include <algorithm>
#include <cerrno>
#include <cmath>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <limits>
#include <set>
#include <sstream>
#include <vector>

#include "hb/common/text.hpp"

namespace hb::common {

namespace {

template <class Items>
std::string list(const Items& items) {
  std::string s;
  for (auto it = items.begin(); it != items.end(); ++it) {
    if (it != items.begin()) s += std::next(it) == items.end() ? " or " : ", ";
    s += "'" + std::string(*it) + "'";
  }
  return s;
}

}  // namespace

JsonError::JsonError(std::string file, std::string json_path, std::string reason)
    : std::runtime_error(file + ": " + (json_path.empty() ? std::string("(document)") : json_path) +
                         ": " + reason),
      file_(std::move(file)),
      json_path_(std::move(json_path)),
      reason_(std::move(reason)) {}

const char* json_type_name(const Json& j) {
  if (j.is_object()) return "an object";
  if (j.is_array()) return "an array";
  if (j.is_string()) return "a string";
  if (j.is_boolean()) return "a boolean";
  if (j.is_number()) return "a number";
  return "null";
}

Json parse_json(const std::string& text, const std::string& file) {
  // The parser reports keys as it meets them; a stack of open containers gives their paths.
  struct Frame {
    bool array = false;
    std::size_t index = 0;
    std::string path;
    std::string key;
    std::set<std::string> keys;
  };
  std::vector<Frame> stack;
  std::optional<JsonError> duplicate;
  auto child_path = [&stack]() -> std::string {
    if (stack.empty()) return "";
    const Frame& f = stack.back();
    return f.array ? JsonReader::index_path(f.path, f.index) : JsonReader::key_path(f.path, f.key);
  };
  Json::parser_callback_t callback = [&](int, nlohmann::json::parse_event_t event, Json& parsed) {
    using E = nlohmann::json::parse_event_t;
    switch (event) {
      case E::object_start:
      case E::array_start:
        stack.push_back(Frame{event == E::array_start, 0, child_path(), {}, {}});
        break;
      case E::key: {
        Frame& f = stack.back();
        f.key = parsed.get<std::string>();
        if (!f.keys.insert(f.key).second && !duplicate)
          duplicate.emplace(file, f.path, "duplicate key '" + f.key + "'");
        break;
      }
      case E::object_end:
      case E::array_end:
        stack.pop_back();
        if (!stack.empty() && stack.back().array) ++stack.back().index;
        break;
      case E::value:
        if (!stack.empty() && stack.back().array) ++stack.back().index;
        break;
    }
    return true;
  };
  Json doc;
  try {
    doc = Json::parse(text, callback, /*allow_exceptions=*/true, /*ignore_comments=*/false);
  } catch (const nlohmann::json::parse_error& e) {
    // what() is "[json.exception.parse_error.101] parse error at line 3, column 5: ...";
    // keep nlohmann's position and message, drop its exception id.
    const std::string what = e.what();
    const std::string marker = "parse error ";
    const auto at = what.find(marker);
    throw JsonError(
        file, "",
        "malformed JSON" +
            (at == std::string::npos ? ": " + what : " " + what.substr(at + marker.size())));
  } catch (const nlohmann::json::exception& e) {
    // A number too large for a double (1e400) is out_of_range, not parse_error.
    const std::string what = e.what();
    const auto id_end = what.find("] ");
    throw JsonError(
        file, "",
        "malformed JSON: " + (id_end == std::string::npos ? what : what.substr(id_end + 2)));
  }
  if (duplicate) throw *duplicate;
  return doc;
}

std::string read_text_file(const std::string& path) {
  std::error_code ec;
  if (std::filesystem::is_directory(path, ec)) throw JsonError(path, "", "is a directory");
  std::ifstream in(path, std::ios::binary);
  if (!in) throw JsonError(path, "", std::string("cannot open: ") + std::strerror(errno));
  std::ostringstream text;
  text << in.rdbuf();
  if (in.bad()) throw JsonError(path, "", std::string("cannot read: ") + std::strerror(errno));
  return text.str();
}

JsonReader::JsonReader(const Json& value, std::string file, std::string path)
    : value_(&value), file_(std::move(file)), path_(std::move(path)) {}

void JsonReader::fail(const std::string& reason) const { throw JsonError(file_, path_, reason); }

std::string JsonReader::key_path(const std::string& parent, std::string_view key) {
  return parent.empty() ? std::string(key) : parent + "." + std::string(key);
}

std::string JsonReader::index_path(const std::string& parent, std::size_t index) {
  return parent + "[" + std::to_string(index) + "]";
}

const JsonReader& JsonReader::object(std::initializer_list<std::string_view> allowed) const {
  if (!value_->is_object()) fail(std::string("must be an object, not ") + json_type_name(*value_));
  for (const auto& [key, v] : value_->items())
    if (std::find(allowed.begin(), allowed.end(), key) == allowed.end()) {
      // A misspelt key is the common case: name the one that was probably meant.
      const std::string guess =
          nearest(key, std::vector<std::string>(allowed.begin(), allowed.end()));
      fail("unknown key '" + key + "'" + (guess.empty() ? "" : " (did you mean " + guess + "?)"));
    }
  return *this;
}

bool JsonReader::has(std::string_view key) const {
  return value_->is_object() && value_->find(key) != value_->end();
}

std::optional<JsonReader> JsonReader::get(std::string_view key) const {
  if (!value_->is_object()) fail(std::string("must be an object, not ") + json_type_name(*value_));
  const auto it = value_->find(key);
  if (it == value_->end()) return std::nullopt;
  return JsonReader(*it, file_, key_path(path_, key));
}

JsonReader JsonReader::at(std::string_view key) const {
  auto member = get(key);
  if (!member) throw JsonError(file_, key_path(path_, key), "is required");
  return *member;
}

std::size_t JsonReader::array(bool non_empty) const {
  if (!value_->is_array()) fail(std::string("must be an array, not ") + json_type_name(*value_));
  if (non_empty && value_->empty()) fail("must not be empty");
  return value_->size();
}

JsonReader JsonReader::operator[](std::size_t index) const {
  return JsonReader((*value_)[index], file_, index_path(path_, index));
}

double JsonReader::number(Bound bound) const {
  if (!value_->is_number()) fail(std::string("must be a number, not ") + json_type_name(*value_));
  const double v = value_->get<double>();
  if (!std::isfinite(v)) fail("must be a finite number");
  if (bound == Bound::positive && !(v > 0.0)) fail("must be > 0");
  if (bound == Bound::non_negative && !(v >= 0.0)) fail("must be >= 0");
  return v;
}

std::uint64_t JsonReader::integer(std::uint64_t lo, std::uint64_t hi) const {
  const std::string range = hi == std::numeric_limits<std::uint64_t>::max()
                                ? " " + std::to_string(lo) + " or more"
                                : " " + std::to_string(lo) + ".." + std::to_string(hi);
  if (!value_->is_number()) fail(std::string("must be an integer, not ") + json_type_name(*value_));
  std::uint64_t v = 0;
  if (value_->is_number_unsigned()) {
    v = value_->get<std::uint64_t>();  // exact: a seed may use all 64 bits
  } else {
    const double d = value_->get<double>();
    if (std::floor(d) != d) fail("must be an integer");
    if (d < static_cast<double>(lo) || d > static_cast<double>(hi))
      fail("must be an integer" + range);
    v = static_cast<std::uint64_t>(d);
  }
  if (v < lo || v > hi) fail("must be an integer" + range);
  return v;
}

std::size_t JsonReader::count(std::size_t max) const {
  if (!value_->is_number()) fail(std::string("must be an integer, not ") + json_type_name(*value_));
  const double v = value_->get<double>();
  if (std::floor(v) != v) fail("must be an integer");
  if (v < 1.0) fail("must be >= 1");
  if (v > static_cast<double>(max)) fail("must be <= " + std::to_string(max));
  return static_cast<std::size_t>(v);
}

bool JsonReader::boolean() const {
  if (!value_->is_boolean())
    fail(std::string("must be true or false, not ") + json_type_name(*value_));
  return value_->get<bool>();
}

std::string JsonReader::string(bool non_empty) const {
  if (!value_->is_string()) fail(std::string("must be a string, not ") + json_type_name(*value_));
  std::string s = value_->get<std::string>();
  if (non_empty && s.empty()) fail("must not be empty");
  return s;
}

std::string JsonReader::choice(std::initializer_list<std::string_view> choices) const {
  const std::string s = string();
  if (std::find(choices.begin(), choices.end(), s) == choices.end())
    fail("must be " + list(choices) + ", not '" + s + "'");
  return s;
}

std::string JsonReader::choice(const std::vector<std::string>& choices) const {
  const std::string s = string();
  if (std::find(choices.begin(), choices.end(), s) == choices.end())
    fail("must be " + list(choices) + ", not '" + s + "'");
  return s;
}

std::array<double, 3> JsonReader::vec3(Bound bound) const {
  if (!value_->is_array() || value_->size() != 3) fail("must be an array of 3 numbers [x, y, z]");
  std::array<double, 3> v{};
  for (std::size_t i = 0; i < 3; ++i) v[i] = (*this)[i].number(bound);
  return v;
}

std::array<std::array<double, 3>, 3> JsonReader::mat3() const {
  if (!value_->is_array() || value_->size() != 3) fail("must be a 3×3 array of numbers");
  std::array<std::array<double, 3>, 3> m{};
  for (std::size_t i = 0; i < 3; ++i) m[i] = (*this)[i].vec3();
  return m;
}

}  // namespace hb::common
