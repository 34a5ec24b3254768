#pragma once
// Hashing, identifiers and files for the bench application.
#include <chrono>
#include <string>

namespace hb::app {

std::string sha256_hex(const std::string& data);
std::string new_uuid();
// The whole file; InputError naming it when it cannot be read.
std::string read_file_text(const std::string& path);
// Creates parent folders; InputError naming the file when it cannot be written.
void write_file_text(const std::string& path, const std::string& text);
// Creates the file, which must not exist yet (a report is never overwritten), and its parent
// folders; InputError naming the file otherwise.
void write_new_file(const std::string& path, const std::string& text);
// Creates the folder if needed and proves a file can be written in it; InputError naming
// `what` and the folder when not, before anything of a run moves.
void check_writable_folder(const std::string& path, const std::string& what);
// A serial as a file name: anything but [A-Za-z0-9._-] becomes '_'.
std::string safe_file_name(const std::string& s);
// The real time now, ISO 8601 UTC with milliseconds.
std::string now_iso();
// A wall-clock time as ISO 8601 UTC with milliseconds, the form of every stored and served time.
std::string iso_utc(std::chrono::system_clock::time_point t);

}  // namespace hb::app
