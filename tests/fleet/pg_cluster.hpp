#pragma once
// A throwaway PostgreSQL cluster for the fleet tests and benchmarks, started by them: Debian's
// initdb and pg_ctl into a fresh temporary folder, listening on a Unix socket in that folder
// and on 127.0.0.1 at a free port, stopped and removed when the process exits (normally, by
// a failed assertion or an exception). PostgreSQL refuses to run as root, so as root the
// cluster runs as the `postgres` user the package creates, in a folder it owns.
//
// TLS is on, with a certificate made here for 127.0.0.1 (openssl), and the database
// kTlsDatabase admits TCP logins over TLS only, so a test can tell a TLS connection from a
// plain one by whether it gets in.
#include <libpq-fe.h>
#include <netinet/in.h>
#include <pwd.h>
#include <sys/socket.h>
#include <unistd.h>

#include <signal.h>

#include <algorithm>
#include <cerrno>
#include <cstdlib>
#include <exception>
#include <filesystem>
#include <fstream>
#include <random>
#include <sstream>
#include <stdexcept>
#include <string>
#include <vector>

namespace hb::fleet_test {

inline std::string sh_quote(const std::string& s) {
  std::string q = "'";
  for (char c : s) q += c == '\'' ? std::string("'\\''") : std::string(1, c);
  return q + "'";
}

class PgCluster {
 public:
  // A role with a password, for the tests of how passwords are given (TCP only: the socket
  // trusts local users).
  static constexpr const char* kUser = "fleet";
  static constexpr const char* kPassword = "s3cr3t-Pa55";
  // Owned by kUser; its TCP logins must use TLS (hostnossl lines reject the others).
  static constexpr const char* kTlsDatabase = "tls_only";

  // The cluster of this process, started on first use. Throws std::runtime_error with one
  // line saying what is missing or what failed.
  static PgCluster& get() {
    static PgCluster cluster;
    return cluster;
  }

  PgCluster(const PgCluster&) = delete;
  PgCluster& operator=(const PgCluster&) = delete;
  ~PgCluster() {
    stop();
    instance_ = nullptr;
  }

  // A new, empty database; its URI over the Unix socket as the superuser (no password).
  std::string create_database() {
    const std::string name = "t" + std::to_string(++databases_) + "_" + std::to_string(getpid());
    exec("postgres", "CREATE DATABASE " + name);
    return uri(name);
  }
  std::string uri(const std::string& db) const {
    return "postgresql://postgres@/" + db + "?host=" + dir_.string() +
           "&port=" + std::to_string(port_);
  }
  // postgresql://fleet@127.0.0.1:PORT/DB, without a password.
  std::string tcp_uri(const std::string& db) const {
    return std::string("postgresql://") + kUser + "@127.0.0.1:" + std::to_string(port_) + "/" + db;
  }
  static std::string db_of(const std::string& uri) {
    const auto slash = uri.find('/', uri.find("://") + 3);
    return uri.substr(slash + 1, uri.find('?') - slash - 1);
  }
  int port() const { return port_; }
  // The server's certificate, self-signed: the root a client verifies it with.
  std::filesystem::path certificate() const { return dir_ / "server.crt"; }
  const std::filesystem::path& dir() const { return dir_; }

  // Runs SQL as the superuser; every row's columns joined by '|', rows by '\n'.
  std::string exec(const std::string& db, const std::string& sql) const {
    PGconn* c = PQconnectdb(uri(db).c_str());
    if (PQstatus(c) != CONNECTION_OK) {
      std::string why = PQerrorMessage(c);
      PQfinish(c);
      throw std::runtime_error("test cluster: " + why);
    }
    PGresult* r = PQexec(c, sql.c_str());
    const auto st = PQresultStatus(r);
    if (st != PGRES_COMMAND_OK && st != PGRES_TUPLES_OK) {
      std::string why = PQresultErrorMessage(r);
      PQclear(r);
      PQfinish(c);
      throw std::runtime_error("test cluster: " + sql + ": " + why);
    }
    std::string out;
    for (int i = 0; i < PQntuples(r); ++i) {
      if (i) out += '\n';
      for (int j = 0; j < PQnfields(r); ++j)
        out += (j ? "|" : "") + std::string(PQgetvalue(r, i, j));
    }
    PQclear(r);
    PQfinish(c);
    return out;
  }
  long long count(const std::string& db, const std::string& sql) const {
    return std::stoll(exec(db, sql));
  }

 private:
  PgCluster() {
    bin_ = find_bindir();
    std::random_device rd;
    dir_ = std::filesystem::temp_directory_path() /
           ("hb-pg-" + std::to_string(getpid()) + "-" + std::to_string(rd() % 100000));
    const passwd* pw = nullptr;
    if (geteuid() == 0) {
      pw = getpwnam("postgres");
      if (!pw)
        throw std::runtime_error(
            "test cluster: running as root and there is no user 'postgres' to run PostgreSQL "
            "as: install the Debian package postgresql");
      as_ = "runuser -u postgres -- ";
    }
    reap_orphans();
    std::filesystem::create_directories(dir_);
    if (pw && chown(dir_.c_str(), pw->pw_uid, pw->pw_gid) != 0)
      throw std::runtime_error("test cluster: cannot give " + dir_.string() + " to postgres");
    // The static's destructor stops the cluster on a normal exit; an uncaught exception ends
    // in std::terminate, which runs no destructors.
    static std::terminate_handler previous = std::set_terminate([] {
      if (instance_) instance_->stop();
      previous ? previous() : std::abort();
    });
    instance_ = this;
    try {
      start();
    } catch (...) {
      stop();  // no destructor runs for an object whose constructor threw
      instance_ = nullptr;
      throw;
    }
  }

  void start() {
    // The superuser's password: only for TCP logins, which no test makes as it.
    const auto pwfile = dir_ / "pw";
    std::ofstream(pwfile) << "bootstrap\n";
    run(bin_ / "initdb", "-D " + sh_quote((dir_ / "data").string()) +
                             " -U postgres --auth-local=trust --auth-host=scram-sha-256 --pwfile=" +
                             sh_quote(pwfile.string()) + " --no-sync -E UTF8 --locale=C.UTF-8");
    // TLS: a one-day self-signed certificate for 127.0.0.1; the key readable by its owner only,
    // as the server demands.
    run("openssl",
        "req -x509 -newkey rsa:2048 -nodes -days 1 -subj /CN=127.0.0.1 -addext "
        "subjectAltName=IP:127.0.0.1 -keyout " +
            sh_quote((dir_ / "server.key").string()) + " -out " +
            sh_quote((dir_ / "server.crt").string()));
    run("chmod", "600 " + sh_quote((dir_ / "server.key").string()));
    // The first matching line wins: TLS-only logins to kTlsDatabase, before initdb's lines.
    const auto hba = dir_ / "data" / "pg_hba.conf";
    std::string lines = std::string("hostssl ") + kTlsDatabase +
                        " all 127.0.0.1/32 scram-sha-256\nhostnossl " + kTlsDatabase +
                        " all 127.0.0.1/32 reject\n";
    {
      std::ifstream in(hba);
      lines += std::string(std::istreambuf_iterator<char>(in), {});
    }
    std::ofstream(hba) << lines;
    // A free port: the kernel's pick, released just before the server takes it.
    for (int attempt = 0; attempt < 5; ++attempt) {
      port_ = free_port();
      const std::string options = "-k " + dir_.string() + " -p " + std::to_string(port_) +
                                  " -c listen_addresses=127.0.0.1 -c fsync=off "
                                  "-c synchronous_commit=off -c full_page_writes=off "
                                  "-c max_connections=40 -c ssl=on -c ssl_cert_file=" +
                                  (dir_ / "server.crt").string() +
                                  " -c ssl_key_file=" + (dir_ / "server.key").string();
      try {
        run(bin_ / "pg_ctl", "-D " + sh_quote((dir_ / "data").string()) + " -l " +
                                 sh_quote((dir_ / "log").string()) + " -w -t 60 -o " +
                                 sh_quote(options) + " start");
        break;
      } catch (const std::runtime_error&) {
        if (attempt == 4) throw;
      }
    }
    exec("postgres",
         std::string("CREATE ROLE ") + kUser + " LOGIN CREATEDB PASSWORD '" + kPassword + "'");
    exec("postgres", std::string("CREATE DATABASE ") + kTlsDatabase + " OWNER " + kUser);
  }

  void stop() {
    // A server that pg_ctl started, or may have half started, leaves its pid file.
    if (!dir_.empty() && std::filesystem::exists(dir_ / "data" / "postmaster.pid")) {
      std::system((as_ + sh_quote((bin_ / "pg_ctl").string()) + " -D " +
                   sh_quote((dir_ / "data").string()) + " -m immediate stop >/dev/null 2>&1")
                      .c_str());
    }
    if (!dir_.empty()) {
      std::error_code ec;
      std::filesystem::remove_all(dir_, ec);
      dir_.clear();
    }
  }

  // Clusters left by test processes that were killed (SIGKILL runs no clean-up): stopped and
  // removed by the next one.
  void reap_orphans() const {
    std::error_code ec;
    for (const auto& e :
         std::filesystem::directory_iterator(std::filesystem::temp_directory_path(), ec)) {
      const std::string name = e.path().filename().string();
      if (name.rfind("hb-pg-", 0) != 0) continue;
      const auto dash = name.find('-', 6);
      if (dash == std::string::npos) continue;
      const int pid = std::atoi(name.substr(6, dash - 6).c_str());
      if (pid <= 0 || pid == getpid() || kill(pid, 0) == 0 || errno != ESRCH) continue;
      std::system((as_ + sh_quote((bin_ / "pg_ctl").string()) + " -D " +
                   sh_quote((e.path() / "data").string()) + " -m immediate stop >/dev/null 2>&1")
                      .c_str());
      std::filesystem::remove_all(e.path(), ec);
    }
  }

  static std::filesystem::path find_bindir() {
    std::vector<std::filesystem::path> found;
    std::error_code ec;
    for (const auto& e : std::filesystem::directory_iterator("/usr/lib/postgresql", ec))
      if (std::filesystem::exists(e.path() / "bin" / "initdb") &&
          std::filesystem::exists(e.path() / "bin" / "pg_ctl"))
        found.push_back(e.path() / "bin");
    if (found.empty())
      throw std::runtime_error(
          "test cluster: no initdb/pg_ctl in /usr/lib/postgresql/*/bin: install the Debian "
          "package postgresql");
    std::sort(found.begin(), found.end(), [](const auto& a, const auto& b) {
      return std::stoi(a.parent_path().filename().string()) <
             std::stoi(b.parent_path().filename().string());
    });
    return found.back();
  }

  static int free_port() {
    const int s = socket(AF_INET, SOCK_STREAM, 0);
    sockaddr_in a{};
    a.sin_family = AF_INET;
    a.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
    socklen_t len = sizeof a;
    if (bind(s, reinterpret_cast<sockaddr*>(&a), sizeof a) != 0 ||
        getsockname(s, reinterpret_cast<sockaddr*>(&a), &len) != 0) {
      close(s);
      throw std::runtime_error("test cluster: cannot find a free port on 127.0.0.1");
    }
    close(s);
    return ntohs(a.sin_port);
  }

  void run(const std::filesystem::path& exe, const std::string& args) const {
    const auto log = dir_ / "cmd.log";
    const std::string cmd =
        as_ + sh_quote(exe.string()) + " " + args + " >" + sh_quote(log.string()) + " 2>&1";
    if (std::system(cmd.c_str()) != 0) {
      std::ifstream in(log);
      std::string line, last;
      while (std::getline(in, line))
        if (!line.empty()) last = line;
      std::ifstream server_log(dir_ / "log");
      while (std::getline(server_log, line))
        if (line.find("FATAL") != std::string::npos) last = line;
      throw std::runtime_error("test cluster: " + exe.filename().string() + " failed: " + last);
    }
  }

  std::filesystem::path bin_;
  std::filesystem::path dir_;
  std::string as_;
  int port_ = 0;
  int databases_ = 0;
  static inline PgCluster* instance_ = nullptr;
};

}  // namespace hb::fleet_test
