#pragma once
// What the central store's parts share: the connection and the schema's migrations.
#include <memory>
#include <set>
#include <string>

#include "hb/db/pg/central.hpp"
#include "pq.hpp"

namespace hb::db::pg {

struct CentralStore::Impl {
  std::unique_ptr<detail::Conn> conn;
  // Sample partitions known to exist on this connection, by first day of month.
  std::set<std::string> partitions;
};

namespace detail {

// Brings the central schema to the latest version in one transaction, serialised between
// benches by an advisory lock; refuses a database some other program owns or a newer schema.
int migrate(Conn& c);
// The version the database is at; 0 when it has no bench schema.
int schema_version(Conn& c);
int latest_version();
// The partition of `samples` for the month starting `month` ("YYYY-MM-01"), created if absent.
void ensure_partition(CentralStore::Impl& impl, const std::string& month);

}  // namespace detail
}  // namespace hb::db::pg
