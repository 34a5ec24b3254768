#pragma once
// Small helpers of the bench program: hashing, identifiers, files.
#include <string>

namespace hb::bench {

std::string sha256_hex(const std::string& data);
std::string new_uuid();
std::string read_file_text(const std::string& path);                     // throws UsageError
void write_file_text(const std::string& path, const std::string& text);  // creates parent dirs
// A serial as a file name: anything but [A-Za-z0-9._-] becomes '_'.
std::string safe_file_name(const std::string& s);

}  // namespace hb::bench
