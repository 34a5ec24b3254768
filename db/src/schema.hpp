#pragma once
// The schema as forward migrations: migration N turns a version N-1 file into version N.
// A released migration is never edited; a change to the schema is a new one appended.
#include <sqlite3.h>

#include <span>

namespace hb::db::detail {

struct Migration {
  int version;
  const char* sql;
};

std::span<const Migration> migrations();

// Brings the file to the latest version, all pending migrations in one transaction, and
// refuses a file written by newer code or one that is some other program's database.
// Returns the version the file is at.
int migrate(sqlite3* db);

// The version recorded in the file; 0 for a file without a schema_version table.
int file_version(sqlite3* db, const char* operation);

}  // namespace hb::db::detail
