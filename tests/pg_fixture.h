// A real PostgreSQL server for the store tests: initdb in a temporary directory of its own, then
// `postgres` on 127.0.0.1 with a free port (postgres cannot take port 0: one is picked by binding
// port 0 and releasing it, retried on a collision) and its unix socket in that directory. CI runs
// as root and postgres refuses root, so with euid 0 both run as `nobody` (the directory chowned
// to it). Password authentication (scram-sha-256) on TCP: the tests connect as they would in
// production. The binaries come from Debian's postgresql package (/usr/lib/postgresql/N/bin);
// PostgresServer::Binaries() says why a test must skip when they are absent.
#pragma once

#include <fcntl.h>
#include <grp.h>
#include <gtest/gtest.h>
#include <netinet/in.h>
#include <pwd.h>
#include <signal.h>
#include <sys/prctl.h>
#include <sys/socket.h>
#include <sys/stat.h>
#include <sys/wait.h>
#include <unistd.h>

#include <atomic>
#include <chrono>
#include <filesystem>
#include <fstream>
#include <memory>
#include <string>
#include <thread>
#include <vector>

#include "absl/strings/str_cat.h"
#include "store/pg_conn.h"
#include "tests/temp_dir.h"

namespace wxroute::testing_support {

class PostgresServer {
 public:
  static constexpr const char* kUser = "wxroute";
  static constexpr const char* kPassword = "pg-test-secret-7f3a";

  // The directory holding initdb and postgres, or "" when none is installed.
  static std::string Binaries() {
    namespace fs = std::filesystem;
    std::error_code ec;
    std::string best;
    for (const auto& entry : fs::directory_iterator("/usr/lib/postgresql", ec)) {
      const std::string bin = entry.path().string() + "/bin";
      if (fs::exists(bin + "/initdb", ec) && fs::exists(bin + "/postgres", ec) && bin > best) {
        best = bin;
      }
    }
    return best;
  }

  // Why PostgreSQL tests cannot run here ("" when they can).
  static std::string SkipReason() {
    if (Binaries().empty()) {
      return "PostgreSQL is not installed (no /usr/lib/postgresql/*/bin/initdb and postgres; "
             "scripts/setup.sh installs Debian's postgresql package)";
    }
    return "";
  }

  // initdb and start; nullptr (with `error`) on failure.
  static std::unique_ptr<PostgresServer> Start(std::string* error) {
    std::unique_ptr<PostgresServer> server(new PostgresServer());
    if (!server->Init(error)) return nullptr;
    for (int attempt = 0; attempt < 8; ++attempt) {
      server->port_ = FreePort();
      if (server->Launch(error)) return server;
    }
    return nullptr;
  }

  // One server for the whole test process (CTest runs each test case in its own process),
  // started on first use; nullptr with `error` when it cannot start.
  static PostgresServer* Shared(std::string* error) {
    static std::string* failure = new std::string;
    static PostgresServer* shared = [] {
      std::unique_ptr<PostgresServer> s = Start(failure);
      return s.release();  // stopped by the atexit hook below
    }();
    static const bool hooked = [] {
      std::atexit([] { delete shared; });
      return true;
    }();
    (void)hooked;
    if (shared == nullptr) *error = *failure;
    return shared;
  }

  ~PostgresServer() {
    if (getpid() != owner_) return;
    Stop();
  }
  PostgresServer(const PostgresServer&) = delete;
  PostgresServer& operator=(const PostgresServer&) = delete;

  int port() const { return port_; }
  const std::string& dir() const { return dir_.path(); }

  // A URL without the password (the caller passes it), or with it.
  std::string Url(const std::string& database = "postgres") const {
    return absl::StrCat("postgresql://", kUser, "@127.0.0.1:", port_, "/", database);
  }
  std::string UrlWithPassword(const std::string& database = "postgres") const {
    return absl::StrCat("postgresql://", kUser, ":", kPassword, "@127.0.0.1:", port_, "/",
                        database);
  }

  // Creates a fresh database and returns its name ("t1", "t2", ...).
  std::string NewDatabase(std::string* error) {
    static std::atomic<int> next{0};
    const std::string name = absl::StrCat("t", ++next);
    if (!Sql("postgres", absl::StrCat("CREATE DATABASE ", name), error)) return "";
    return name;
  }

  // Runs statements as the superuser in `database`; false with `error` on failure.
  bool Sql(const std::string& database, const std::string& sql, std::string* error) {
    auto conn = store::PgConnection::Connect(Url(database), kPassword, "test");
    if (!conn.ok()) {
      *error = std::string(conn.status().message());
      return false;
    }
    auto lock = (*conn)->Lock();
    const Status s = (*conn)->Script("test sql", sql);
    if (!s.ok()) *error = std::string(s.message());
    return s.ok();
  }
  // The first value of a query, as text ("" on error or no row).
  std::string Query(const std::string& database, const std::string& sql) {
    auto conn = store::PgConnection::Connect(Url(database), kPassword, "test");
    if (!conn.ok()) return "";
    auto lock = (*conn)->Lock();
    auto r = (*conn)->Exec("test query", sql);
    if (!r.ok() || r->rows() == 0) return "";
    return r->Text(0, 0);
  }

  // Fast shutdown (SIGINT: sessions end, everything committed is kept), waiting for the end.
  void Stop() {
    if (pid_ <= 0) return;
    kill(pid_, SIGINT);
    int status = 0;
    for (int i = 0; i < 300; ++i) {
      if (waitpid(pid_, &status, WNOHANG) == pid_) {
        pid_ = -1;
        return;
      }
      std::this_thread::sleep_for(std::chrono::milliseconds(50));
    }
    kill(pid_, SIGQUIT);
    waitpid(pid_, &status, 0);
    pid_ = -1;
  }

  // Starts again on the same port after Stop.
  bool Restart(std::string* error) {
    for (int attempt = 0; attempt < 20; ++attempt) {
      if (Launch(error)) return true;
      std::this_thread::sleep_for(std::chrono::milliseconds(200));
    }
    return false;
  }

  std::string Log() const {
    std::ifstream in(dir() + "/postgres.log");
    return std::string(std::istreambuf_iterator<char>(in), {});
  }

 private:
  PostgresServer() : dir_("pg"), owner_(getpid()) {}

  static int FreePort() {
    const int fd = socket(AF_INET, SOCK_STREAM, 0);
    sockaddr_in addr{};
    addr.sin_family = AF_INET;
    addr.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
    addr.sin_port = 0;
    socklen_t len = sizeof addr;
    int port = 0;
    if (bind(fd, reinterpret_cast<sockaddr*>(&addr), sizeof addr) == 0 &&
        getsockname(fd, reinterpret_cast<sockaddr*>(&addr), &len) == 0) {
      port = ntohs(addr.sin_port);
    }
    close(fd);
    return port;
  }

  // Runs `argv` (as nobody when root) with output to `log`; returns the pid.
  pid_t Spawn(const std::vector<std::string>& argv, const std::string& log, bool die_with_us) {
    std::vector<std::string> args = argv;
    std::vector<char*> cargs;
    for (std::string& a : args) cargs.push_back(a.data());
    cargs.push_back(nullptr);
    const int out = open(log.c_str(), O_WRONLY | O_CREAT | O_APPEND | O_CLOEXEC, 0644);
    const pid_t pid = fork();
    if (pid != 0) {
      if (out >= 0) close(out);
      return pid;
    }
    if (out >= 0) {
      dup2(out, 1);
      dup2(out, 2);
    }
    const int devnull = open("/dev/null", O_RDONLY);
    if (devnull >= 0) dup2(devnull, 0);
    if (geteuid() == 0) {
      if (setgroups(0, nullptr) != 0 || setgid(gid_) != 0 || setuid(uid_) != 0) _exit(126);
    }
    // After the credentials changed (which clears it): stop when the test process dies.
    if (die_with_us) prctl(PR_SET_PDEATHSIG, SIGQUIT);
    execv(cargs[0], cargs.data());
    _exit(127);
  }

  bool Init(std::string* error) {
    bin_ = Binaries();
    if (bin_.empty()) {
      *error = SkipReason();
      return false;
    }
    if (geteuid() == 0) {
      const passwd* nobody = getpwnam("nobody");
      if (nobody == nullptr) {
        *error = "running as root and there is no user nobody to run postgres as";
        return false;
      }
      uid_ = nobody->pw_uid;
      gid_ = nobody->pw_gid;
      if (chown(dir().c_str(), uid_, gid_) != 0) {
        *error = "cannot chown " + dir() + " to nobody";
        return false;
      }
    }
    chmod(dir().c_str(), 0755);
    const std::string pwfile = dir() + "/pwfile";
    { std::ofstream(pwfile) << kPassword << "\n"; }
    if (geteuid() == 0 && chown(pwfile.c_str(), uid_, gid_) != 0) {
      *error = "cannot chown the password file";
      return false;
    }
    const pid_t pid = Spawn({bin_ + "/initdb", "-D", dir() + "/data", "-U", kUser,
                             "--pwfile=" + pwfile, "--auth-local=trust",
                             "--auth-host=scram-sha-256", "-E", "UTF8", "--locale=C", "--no-sync"},
                            dir() + "/initdb.log", false);
    int status = 0;
    if (pid < 0 || waitpid(pid, &status, 0) != pid || !WIFEXITED(status) ||
        WEXITSTATUS(status) != 0) {
      std::ifstream in(dir() + "/initdb.log");
      *error = "initdb failed: " + std::string(std::istreambuf_iterator<char>(in), {});
      return false;
    }
    return true;
  }

  // Starts postgres on port_ and waits until it accepts connections; false if it exited.
  bool Launch(std::string* error) {
    pid_ = Spawn({bin_ + "/postgres", "-D", dir() + "/data", "-p", std::to_string(port_), "-c",
                  "listen_addresses=127.0.0.1", "-c", "unix_socket_directories=" + dir(), "-c",
                  "max_connections=100", "-c", "shared_buffers=32MB"},
                 dir() + "/postgres.log", true);
    if (pid_ < 0) {
      *error = "fork failed";
      return false;
    }
    for (int i = 0; i < 600; ++i) {
      int status = 0;
      if (waitpid(pid_, &status, WNOHANG) == pid_) {
        pid_ = -1;
        *error = "postgres exited: " + Log();
        return false;
      }
      std::string ignored;
      if (Query("postgres", "SELECT 1") == "1") return true;
      std::this_thread::sleep_for(std::chrono::milliseconds(50));
    }
    *error = "postgres did not accept connections within 30 s: " + Log();
    Stop();
    return false;
  }

  ScopedTempDir dir_;
  pid_t owner_;
  std::string bin_;
  uid_t uid_ = 0;
  gid_t gid_ = 0;
  int port_ = 0;
  pid_t pid_ = -1;
};

// A store test run on each backend: GetParam() is "sqlite" or "postgresql". For PostgreSQL,
// SetUp starts (or reuses) the process's server, skipping with the reason when it is not
// installed; NewDatabase() then makes a fresh database for the test.
class StoreBackendTest : public ::testing::TestWithParam<std::string> {
 public:
  // Test names end in /sqlite and /postgresql.
  static std::string Name(const ::testing::TestParamInfo<std::string>& param) {
    return param.param;
  }

 protected:
  void SetUp() override {
    if (sqlite()) return;
    if (const std::string why = PostgresServer::SkipReason(); !why.empty()) GTEST_SKIP() << why;
    std::string error;
    pg_ = PostgresServer::Shared(&error);
    ASSERT_NE(pg_, nullptr) << error;
  }
  bool sqlite() const { return GetParam() == "sqlite"; }
  // A fresh database's name (also kept in database_).
  std::string NewDatabase() {
    std::string error;
    database_ = pg_->NewDatabase(&error);
    EXPECT_FALSE(database_.empty()) << error;
    return database_;
  }
  PostgresServer* pg_ = nullptr;
  std::string database_;
};

}  // namespace wxroute::testing_support
