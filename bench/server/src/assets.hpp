#pragma once
// The station page's files (bench/web/), built into the program so that an installed `bench`
// serves them from anywhere, with no network and nothing to find at run time.
#include <string_view>

namespace hb::server {

struct Asset {
  std::string_view path;  // "/index.html"
  std::string_view content_type;
  std::string_view data;
};

// nullptr for a path that is not one of the page's files.
const Asset* find_asset(std::string_view path);

}  // namespace hb::server
