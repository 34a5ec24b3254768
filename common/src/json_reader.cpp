#include "hb/common/json_reader.hpp"

#include <algorithm>
#include <cerrno>
#include <cmath>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <limits>
#include <sstream>
#include <unordered_set>
#include <utility>
#include <vector>

#include "hb/common/text.hpp"

namespace hb::common {

namespace {

// The first whole number a uint64 cannot hold, exactly representable as a double.
constexpr double kTwoTo64 = 18446744073709551616.0;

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

namespace {

// Builds the document from the parser's events (nlohmann's SAX interface), so that every limit
// is checked before anything beyond it is allocated. Only the open containers are kept (at
// most max_depth): each knows its current key or index, and the path of a value is joined from
// them only when an error names it.
class LimitedBuilder {
 public:
  LimitedBuilder(const std::string& file, const JsonLimits& limits) : file_(file), limits_(limits) {
    open_.reserve(limits.max_depth);
  }

  bool null() { return put(nullptr); }
  bool boolean(bool v) { return put(v); }
  bool number_integer(Json::number_integer_t v) { return put(v); }
  bool number_unsigned(Json::number_unsigned_t v) { return put(v); }
  bool number_float(Json::number_float_t v, const Json::string_t&) { return put(v); }
  bool string(Json::string_t& v) { return put(std::move(v)); }
  bool binary(Json::binary_t&) { return refuse(path(), "binary data is not JSON"); }

  bool start_object(std::size_t) { return start(false); }
  bool start_array(std::size_t) { return start(true); }
  bool key(Json::string_t& k) {
    Open& o = open_.back();
    if (!o.keys.insert(k).second)
      return refuse(path_of(open_.size() - 1), "duplicate key '" + printable(k) + "'");
    o.key = std::move(k);
    return true;
  }
  bool end_object() { return end(); }
  bool end_array() { return end(); }

  bool parse_error(std::size_t, const std::string&, const nlohmann::detail::exception& e) {
    // what() is "[json.exception.parse_error.101] parse error at line 3, column 5: ...";
    // keep nlohmann's position and message, drop its exception id. A number too large for a
    // double (1e400) is out_of_range 406, not a parse_error.
    const std::string what = e.what();
    const std::string marker = "parse error ";
    const auto at = what.find(marker);
    const auto id_end = what.find("] ");
    const std::string text =
        at != std::string::npos
            ? " " + what.substr(at + marker.size())
            : ": " + (id_end == std::string::npos ? what : what.substr(id_end + 2));
    return refuse("", "malformed JSON" + printable(text, 400));
  }

  const std::optional<JsonError>& error() const { return error_; }
  Json take() { return std::move(root_); }

 private:
  struct Open {
    bool array = false;
    std::string key;  // of the member being read (objects)
    std::vector<Json> items;
    std::vector<std::pair<std::string, Json>> members;
    std::unordered_set<std::string> keys;
  };

  bool count_value() {
    if (++values_ <= limits_.max_values) return true;
    return refuse(path(), "more than " + std::to_string(limits_.max_values) + " values");
  }

  bool put(Json v) { return count_value() && attach(std::move(v)); }

  bool attach(Json v) {
    if (open_.empty())
      root_ = std::move(v);
    else if (open_.back().array)
      open_.back().items.push_back(std::move(v));
    else
      open_.back().members.emplace_back(std::move(open_.back().key), std::move(v));
    return true;
  }

  bool start(bool array) {
    if (!count_value()) return false;
    if (open_.size() >= limits_.max_depth)
      return refuse(path(), "nesting deeper than " + std::to_string(limits_.max_depth) + " levels");
    open_.push_back(Open{array, {}, {}, {}, {}});
    return true;
  }

  bool end() {
    Open o = std::move(open_.back());
    open_.pop_back();
    Json v;
    if (o.array) {
      v = Json::array();
      v.get_ref<Json::array_t&>() = std::move(o.items);
    } else {
      // Built from the members in one go: inserting one at a time would search the ordered
      // map for each key, and copy the members when it grows.
      v = Json::object_t(std::make_move_iterator(o.members.begin()),
                         std::make_move_iterator(o.members.end()));
    }
    return attach(std::move(v));  // counted when it opened
  }

  // The path of the value being read in the container open_[depth - 1]... down to open_[0];
  // a long one is shortened in the middle, its start saying where the nesting began.
  std::string path_of(std::size_t depth) const {
    constexpr std::size_t kHead = 8, kTail = 2;
    std::string p;
    for (std::size_t i = 0; i < depth; ++i) {
      if (depth > kHead + kTail && i == kHead) {
        p += "…";
        i = depth - kTail;
      }
      const Open& o = open_[i];
      p = o.array ? JsonReader::index_path(p, o.items.size())
                  : JsonReader::key_path(p, printable(o.key, 40));
    }
    return p;
  }
  std::string path() const { return path_of(open_.size()); }

  bool refuse(std::string json_path, std::string reason) {
    error_.emplace(file_, std::move(json_path), std::move(reason));
    return false;
  }

  const std::string& file_;
  const JsonLimits& limits_;
  std::vector<Open> open_;
  std::size_t values_ = 0;
  Json root_;
  std::optional<JsonError> error_;
};

}  // namespace

Json parse_json(const std::string& text, const std::string& file, const JsonLimits& limits) {
  if (text.size() > limits.max_bytes)
    throw JsonError(file, "",
                    "larger than " + std::to_string(limits.max_bytes) + " bytes (" +
                        std::to_string(text.size()) + ")");
  LimitedBuilder builder(file, limits);
  const bool ok = Json::sax_parse(text, &builder, nlohmann::json::input_format_t::json,
                                  /*strict=*/true, /*ignore_comments=*/false);
  if (builder.error()) throw *builder.error();
  if (!ok) throw JsonError(file, "", "malformed JSON");
  return builder.take();
}

std::string read_text_file(const std::string& path, std::size_t max_bytes) {
  std::error_code ec;
  if (std::filesystem::is_directory(path, ec)) throw JsonError(path, "", "is a directory");
  std::ifstream in(path, std::ios::binary);
  if (!in) throw JsonError(path, "", std::string("cannot open: ") + std::strerror(errno));
  std::string text;
  std::array<char, 1 << 16> chunk;
  while (in.read(chunk.data(), chunk.size()) || in.gcount() > 0) {
    text.append(chunk.data(), static_cast<std::size_t>(in.gcount()));
    if (text.size() > max_bytes)
      throw JsonError(path, "", "larger than " + std::to_string(max_bytes) + " bytes");
  }
  if (in.bad()) throw JsonError(path, "", std::string("cannot read: ") + std::strerror(errno));
  return text;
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
      fail("unknown key '" + printable(key) + "'" +
           (guess.empty() ? "" : " (did you mean " + guess + "?)"));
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
    // Converting a double outside [0, 2^64) to uint64 is undefined (2^64 itself would come out
    // as 0 here): range-checked before it is converted. double(hi) may round up to 2^64.
    if (d >= kTwoTo64 || d > static_cast<double>(hi))
      fail("must be an integer " + std::to_string(lo) + ".." + std::to_string(hi));
    if (d < static_cast<double>(lo)) fail("must be an integer" + range);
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
  if (v >= kTwoTo64 || v > static_cast<double>(max)) fail("must be <= " + std::to_string(max));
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
    fail("must be " + list(choices) + ", not '" + printable(s) + "'");
  return s;
}

std::string JsonReader::choice(const std::vector<std::string>& choices) const {
  const std::string s = string();
  if (std::find(choices.begin(), choices.end(), s) == choices.end())
    fail("must be " + list(choices) + ", not '" + printable(s) + "'");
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
