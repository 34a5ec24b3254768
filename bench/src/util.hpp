#pragma once
// Small helpers of the bench program: hashing, identifiers, files.
#include <string>

#include "hb/db/store.hpp"

namespace hb::bench {

std::string sha256_hex(const std::string& data);
std::string new_uuid();
std::string read_file_text(const std::string& path);                     // throws UsageError
void write_file_text(const std::string& path, const std::string& text);  // creates parent dirs
// Opens (or creates) the store; a file that cannot be a bench database (no such folder, not
// SQLite, a newer schema) is bad input: UsageError naming the file.
db::Store open_store(const std::string& path);
// A serial as a file name: anything but [A-Za-z0-9._-] becomes '_'.
std::string safe_file_name(const std::string& s);

}  // namespace hb::bench
