#pragma once
// Hashing, identifiers and files for the bench application.
#include <string>

namespace hb::bench {

std::string sha256_hex(const std::string& data);
std::string new_uuid();
// The whole file; InputError naming it when it cannot be read.
std::string read_file_text(const std::string& path);
// Creates parent folders; InputError naming the file when it cannot be written.
void write_file_text(const std::string& path, const std::string& text);
// A serial as a file name: anything but [A-Za-z0-9._-] becomes '_'.
std::string safe_file_name(const std::string& s);
// The real time now, ISO 8601 UTC with milliseconds.
std::string now_iso();

}  // namespace hb::bench
