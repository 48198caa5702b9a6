// The download tests' loopback HTTP server (tests/fetch_server.py) as a test object.
#pragma once

#include <signal.h>

#include <chrono>
#include <filesystem>
#include <fstream>
#include <string>
#include <thread>
#include <vector>

#include "tests/process_support.h"
#include "tests/temp_dir.h"
#include "tests/wait_until.h"

namespace wxroute::testing_support {

inline bool WaitForFile(const std::string& path, std::chrono::seconds bound) {
  return WaitUntil([&] { return std::filesystem::exists(path); }, bound);
}

// tests/fetch_server.py serving `root` (default: tests/data/download/served) on 127.0.0.1 port 0,
// stopped by the destructor.
class FetchServer {
 public:
  explicit FetchServer(int gate_after = 0,
                       const std::string& root = std::string(WXROUTE_TEST_DATA_DIR) +
                                                 "/download/served") {
    std::vector<std::string> args{
        WXROUTE_FETCH_SERVER, "--root",          root,
        "--port-file",        dir_.File("port"), "--log",
        log_path(),           "--gate-after",    std::to_string(gate_after),
        "--gate-file",        gate_file(),       "--release-file",
        release_file()};
    pid_ = Spawn(WXROUTE_PYTHON3, args, dir_.File("server.out"), dir_.File("server.err"));
    if (WaitForFile(dir_.File("port"), std::chrono::seconds(60))) {
      std::ifstream(dir_.File("port")) >> port_;
    }
  }
  ~FetchServer() {
    if (pid_ > 0) {
      kill(pid_, SIGKILL);
      int status = 0;
      WaitFor(pid_, std::chrono::seconds(10), &status);
    }
  }
  int port() const { return port_; }
  std::string log_path() const { return dir_.File("requests.log"); }
  std::string gate_file() const { return dir_.File("gate-hit"); }
  std::string release_file() const { return dir_.File("release"); }
  std::string Log() const { return ReadFile(log_path()); }
  std::string Base(const std::string& mode) const {
    return "http://127.0.0.1:" + std::to_string(port_) + "/" + mode;
  }
  std::string NoaaUrl(const std::string& mode) const {
    return Base(mode) + "/noaa/gfs.{date}/{hh}/atmos/gfs.t{hh}z.pgrb2.1p00.f{fff}";
  }

 private:
  ScopedTempDir dir_;
  pid_t pid_ = -1;
  int port_ = 0;
};

}  // namespace wxroute::testing_support
