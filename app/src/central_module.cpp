#include <dlfcn.h>
#include <unistd.h>

#include <array>
#include <atomic>
#include <filesystem>
#include <mutex>
#include <system_error>
#include <vector>

#include "hb/app/central_module.hpp"

namespace hb::app::central_module {
namespace {

namespace fs = std::filesystem;

// Where the module is looked for: beside the program (the build tree, where every program
// and the module share bin/), then the installed layout, bin/../lib/helmholtz-bench.
std::vector<fs::path> candidates() {
  std::array<char, 4096> exe{};
  const ssize_t n = readlink("/proc/self/exe", exe.data(), exe.size() - 1);
  if (n <= 0) return {};
  const fs::path dir = fs::path(std::string(exe.data(), static_cast<std::size_t>(n))).parent_path();
  return {dir / kFileName, dir.parent_path() / "lib" / "helmholtz-bench" / kFileName};
}

const Functions* load(std::string& why) {
  std::string tried;
  for (const auto& path : candidates()) {
    std::error_code ec;
    if (!fs::exists(path, ec)) {
      tried += (tried.empty() ? "" : ", ") + path.string();
      continue;
    }
    // RTLD_LOCAL: libpq's libraries stay out of the program's symbol scope. Never closed,
    // the module lives as long as the process.
    void* handle = dlopen(path.c_str(), RTLD_NOW | RTLD_LOCAL);
    if (handle == nullptr) {
      why = std::string("cannot load ") + path.string() + ": " + dlerror();
      return nullptr;
    }
    using Entry = const Functions* (*)();
    auto entry = reinterpret_cast<Entry>(dlsym(handle, kEntryPoint));
    const Functions* f = entry ? entry() : nullptr;
    if (f == nullptr || f->version != kVersion) {
      why = path.string() + " is of another version of helmholtz-bench";
      return nullptr;
    }
    return f;
  }
  why = std::string("the central store's support (") + kFileName +
        ") is not installed; looked for " +
        (tried.empty() ? std::string("it beside the program") : tried);
  return nullptr;
}

}  // namespace

namespace {
std::atomic<bool> g_loaded{false};
}  // namespace

const Functions& functions() {
  static std::once_flag once;
  static const Functions* loaded = nullptr;
  static std::string why;
  std::call_once(once, [] {
    loaded = load(why);
    g_loaded = loaded != nullptr;
  });
  if (loaded == nullptr) throw CentralStoreError(why);
  return *loaded;
}

bool loaded() { return g_loaded; }

}  // namespace hb::app::central_module
