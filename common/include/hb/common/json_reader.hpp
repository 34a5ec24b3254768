#pragma once
// Reading JSON input that people write (recipes, configuration files, calibration documents):
// every refusal names the file, the JSON path and what is wrong, e.g.
// "bench.json: sim.sensor.A[0][1]: must be a number, not a string". One reader for every
// document, so every document is refused in the same words.
#include <array>
#include <cstddef>
#include <cstdint>
#include <initializer_list>
#include <optional>
#include <stdexcept>
#include <string>
#include <string_view>
#include <vector>

#include <nlohmann/json.hpp>

namespace hb::common {

// Ordered, so that the first unknown key reported is the first one in the file.
using Json = nlohmann::ordered_json;

class JsonError : public std::runtime_error {
 public:
  JsonError(std::string file, std::string json_path, std::string reason);
  const std::string& file() const { return file_; }
  // "" for the document as a whole (printed "(document)").
  const std::string& json_path() const { return json_path_; }
  const std::string& reason() const { return reason_; }

 private:
  std::string file_, json_path_, reason_;
};

// How much a document may hold. The defaults are far above any recipe, configuration or
// calibration document the bench writes (a paper run's report: 85 KB, 6 levels, 4 000 values),
// and low enough that a hostile one is refused in milliseconds and a few tens of MB. The
// station may give smaller ones for a request body.
struct JsonLimits {
  std::size_t max_depth = 64;        // containers open at once
  std::size_t max_bytes = 4 << 20;   // 4 MiB of text
  std::size_t max_values = 250'000;  // values of every kind, containers included
};

// Parses `text`, refusing duplicate keys (a pasted-over key would otherwise change a run as
// quietly as a typo), numbers beyond double range, and text beyond `limits`, each refusal
// naming the limit and where it was crossed ("nesting deeper than 64 levels"). Time and memory
// are linear in the text: a value's path is only put together when an error names it.
// `file` names the text in errors.
Json parse_json(const std::string& text, const std::string& file, const JsonLimits& limits = {});

// The whole file as text: a missing, unreadable or directory path, or one larger than
// `max_bytes`, is a JsonError naming it. Nothing beyond `max_bytes` is read (a FIFO or
// /dev/zero ends there too).
std::string read_text_file(const std::string& path, std::size_t max_bytes = JsonLimits{}.max_bytes);

enum class Bound { any, positive, non_negative };

// One value of a document at a JSON path. Reads are typed and fail with JsonError at that
// path; the reader never changes the document.
class JsonReader {
 public:
  JsonReader(const Json& value, std::string file, std::string path = "");

  const Json& json() const { return *value_; }
  const std::string& file() const { return file_; }
  const std::string& path() const { return path_; }
  [[noreturn]] void fail(const std::string& reason) const;

  // An object holding no key but `allowed`; returns *this for chaining.
  const JsonReader& object(std::initializer_list<std::string_view> allowed) const;
  bool is_object() const { return value_->is_object(); }
  bool has(std::string_view key) const;
  std::optional<JsonReader> get(std::string_view key) const;  // an optional member
  JsonReader at(std::string_view key) const;                  // a required one: "is required"

  // An array (non-empty unless allowed); returns its size.
  std::size_t array(bool non_empty = true) const;
  JsonReader operator[](std::size_t index) const;

  double number(Bound bound = Bound::any) const;  // finite
  // A whole number in [lo, hi]; 3.0 counts as 3.
  std::uint64_t integer(std::uint64_t lo, std::uint64_t hi) const;
  // A count of things: a whole number from 1 to `max`.
  std::size_t count(std::size_t max) const;
  bool boolean() const;
  std::string string(bool non_empty = false) const;
  // One of `choices`; the error lists them.
  std::string choice(std::initializer_list<std::string_view> choices) const;
  std::string choice(const std::vector<std::string>& choices) const;
  std::array<double, 3> vec3(Bound bound = Bound::any) const;
  std::array<std::array<double, 3>, 3> mat3() const;

  // The child paths: "a.b", "a[3]".
  static std::string key_path(const std::string& parent, std::string_view key);
  static std::string index_path(const std::string& parent, std::size_t index);

 private:
  const Json* value_;
  std::string file_;
  std::string path_;
};

// "an object", "a string", … for messages.
const char* json_type_name(const Json& j);

}  // namespace hb::common
