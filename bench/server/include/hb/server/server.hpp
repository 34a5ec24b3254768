#pragma once
// `bench serve`: the operator station. An HTTP/1.1 server (Boost.Beast) for the station page
// and its JSON API (docs/api.md), running the bench's runs on the same engine as `bench run`.
#include <cstdint>
#include <functional>
#include <optional>
#include <string>
#include <vector>

#include "hb/app/configuration.hpp"

namespace hb::server {

// A person a station's token file names: their token, and what they may do. An operator runs
// the bench; an approver may also approve draft certificates.
struct StationUser {
  std::string token;
  std::string role;  // "operator" | "approver"
  std::string name;
};

struct ServeOptions {
  std::string listen = "127.0.0.1:8080";  // HOST:PORT; port 0 takes a free one
  app::Configuration config;
  std::string db_path = "bench.db";
  std::string recipes_dir = "recipes";
  std::string report_dir = "reports";
  // The secret every API request must carry as `Authorization: Bearer TOKEN`; without one
  // the station listens on loopback addresses only.
  std::optional<std::string> token;
  // Or tokens of named people with their roles: any of them admits a request, and the one
  // given says who asks (an approval needs an approver's).
  std::vector<StationUser> users;
  double sim_speed = 0.0;
  std::optional<std::uint64_t> seed;
};

// Serves until SIGINT, SIGTERM or SIGHUP, which stop a running run safely first; `ready` is
// called with the station's URL once it listens. Returns the exit status: 0, or 3 when a run
// had to be stopped. common::InputError for what is refused before anything is opened: a bad
// listen address, one that is not loopback without a token, a missing recipes folder, an
// address already in use, a bad configuration.
int serve(const ServeOptions& options, const std::function<void(const std::string& url)>& ready);

// The token of a --token-file: its first line, trimmed; InputError when it is missing, empty
// or shorter than 16 characters (a guessable token protects nothing).
std::string read_token_file(const std::string& path);
// The people of a token file with a line per person, `TOKEN ROLE NAME` (the name may hold
// spaces; `#` lines are comments); none for a file of one token alone, which read_token_file
// reads. InputError for a line that is neither, a short token or an unknown role.
std::vector<StationUser> read_station_users(const std::string& path);

}  // namespace hb::server
