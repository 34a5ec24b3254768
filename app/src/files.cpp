#include "hb/app/files.hpp"

#include <glib.h>
#include <uuid/uuid.h>

#include <fcntl.h>
#include <unistd.h>

#include <cerrno>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <sstream>

#include "hb/common/errors.hpp"
#include "hb/instruments/clock.hpp"

namespace hb::app {

std::string sha256_hex(const std::string& data) {
  gchar* hex = g_compute_checksum_for_data(
      G_CHECKSUM_SHA256, reinterpret_cast<const guchar*>(data.data()), data.size());
  std::string out(hex);
  g_free(hex);
  return out;
}

std::string new_uuid() {
  uuid_t id;
  uuid_generate_random(id);
  char text[37];
  uuid_unparse_lower(id, text);
  return text;
}

std::string read_file_text(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) throw common::InputError(path + ": cannot read the file");
  std::ostringstream os;
  os << in.rdbuf();
  return os.str();
}

void write_file_text(const std::string& path, const std::string& text) {
  const auto parent = std::filesystem::path(path).parent_path();
  if (!parent.empty()) std::filesystem::create_directories(parent);
  std::ofstream out(path, std::ios::binary | std::ios::trunc);
  if (!out) throw common::InputError(path + ": cannot write the file");
  out << text;
  if (!out) throw common::InputError(path + ": write failed");
}

void write_new_file(const std::string& path, const std::string& text) {
  const auto parent = std::filesystem::path(path).parent_path();
  std::error_code ec;
  if (!parent.empty()) std::filesystem::create_directories(parent, ec);
  const int fd = ::open(path.c_str(), O_WRONLY | O_CREAT | O_EXCL | O_CLOEXEC, 0644);
  if (fd < 0) throw common::InputError(path + ": cannot create the file: " + std::strerror(errno));
  std::size_t done = 0;
  while (done < text.size()) {
    const ssize_t n = ::write(fd, text.data() + done, text.size() - done);
    if (n < 0 && errno == EINTR) continue;
    if (n <= 0) {
      const int err = errno;
      ::close(fd);
      throw common::InputError(path + ": write failed: " + std::strerror(err));
    }
    done += static_cast<std::size_t>(n);
  }
  if (::close(fd) != 0) throw common::InputError(path + ": write failed: " + std::strerror(errno));
}

void check_writable_folder(const std::string& path, const std::string& what) {
  // The folder, or the nearest of its parents that exists: a check leaves nothing behind.
  std::filesystem::path folder = std::filesystem::absolute(path);
  std::error_code ec;
  while (!std::filesystem::exists(folder, ec) && folder.has_parent_path() &&
         folder.parent_path() != folder)
    folder = folder.parent_path();
  if (!std::filesystem::is_directory(folder, ec))
    throw common::InputError(what + " " + path + ": cannot create the folder: " + folder.string() +
                             " is not a folder");
  std::string probe = (folder / ".bench-write-test-XXXXXX").string();
  const int fd = mkstemp(probe.data());
  if (fd < 0)
    throw common::InputError(what + " " + path + ": cannot write there: " + std::strerror(errno));
  const bool written = ::write(fd, "x", 1) == 1;
  ::close(fd);
  ::unlink(probe.c_str());
  if (!written) throw common::InputError(what + " " + path + ": cannot write there");
}

std::string safe_file_name(const std::string& s) {
  std::string out;
  for (char c : s)
    out +=
        (std::isalnum(static_cast<unsigned char>(c)) || c == '.' || c == '-' || c == '_') ? c : '_';
  if (out.empty() || out[0] == '.') out = "_" + out;
  return out;
}

std::string now_iso() { return instruments::make_real_clock()->wall_time_iso(0.0); }

std::string iso_utc(std::chrono::system_clock::time_point t) { return instruments::iso_utc(t); }

}  // namespace hb::app
