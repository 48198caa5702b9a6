// Running the real binaries from the CLI tests (cli_test, cli_study_test): the wxroute CLI (to the
// end through a shell, or as a child process with a bounded wait) and wxroute-server on loopback
// port 0 in its own temporary folder.
#pragma once

#include <fcntl.h>
#include <gtest/gtest.h>
#include <sys/wait.h>
#include <unistd.h>

#include <array>
#include <atomic>
#include <cerrno>
#include <chrono>
#include <csignal>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <regex>
#include <sstream>
#include <string>
#include <thread>
#include <vector>

#include "tests/temp_dir.h"

namespace wxroute::testing_support {

struct CliRun {
  int exit_code = -1;  // -1: killed by a signal; kTimedOut: did not end in time (then killed)
  std::string out;
  std::string err;
  static constexpr int kTimedOut = -2;
};

// The wxroute-server binary of this build: <build>/server/wxroute-server, next to the CLI's
// <build>/client/wxroute.
inline std::string ServerBinary() {
  std::string binary = WXROUTE_CLI_PATH;
  binary.replace(binary.rfind("client/wxroute"), std::string("client/wxroute").size(),
                 "server/wxroute-server");
  return binary;
}

// A file name in this test process's own temporary directory, unique in the process.
inline std::string UniqueTempPath(const std::string& stem) {
  static std::atomic<int> calls{0};
  return ProcessTempDir().File(stem + "_" + std::to_string(++calls));
}

// Runs `command` with /bin/sh and waits for it to end: its stdout and exit code (stderr is the
// test's own unless the command redirects it; exit_code -1 when it could not run or was killed).
inline CliRun RunCommand(const std::string& command) {
  CliRun r;
  FILE* p = popen(command.c_str(), "r");
  if (!p) return r;
  std::array<char, 4096> buf;
  size_t n = 0;
  while ((n = fread(buf.data(), 1, buf.size(), p)) > 0) r.out.append(buf.data(), n);
  const int status = pclose(p);
  r.exit_code = WIFEXITED(status) ? WEXITSTATUS(status) : -1;
  return r;
}

// Runs `wxroute ARGS` through the shell and waits for it to end: stdout, stderr, exit code.
inline CliRun Wxroute(const std::string& args) {
  // One file per call and process: CTest runs the test cases in parallel.
  const std::string err_path = UniqueTempPath("wxroute_stderr") + ".txt";
  CliRun r = RunCommand(std::string(WXROUTE_CLI_PATH) + " " + args + " 2>" + err_path);
  r.err = ReadFile(err_path);
  std::remove(err_path.c_str());
  return r;
}

// The study id the CLI prints on stderr ("study <32 hex>: ..."), or "".
inline std::string StudyIdFrom(const std::string& err) {
  std::smatch m;
  static const std::regex re("study ([0-9a-f]{32}): ");
  return std::regex_search(err, m, re) ? m[1].str() : "";
}

// Splits "a b  c" at spaces (the arguments of these tests have no quoting).
inline std::vector<std::string> SplitArgs(const std::string& text) {
  std::vector<std::string> out;
  std::istringstream in(text);
  for (std::string word; in >> word;) out.push_back(word);
  return out;
}

// Forks and execs `binary args...` with stdout and stderr to the given files (one file when they
// are the same) and, unless `cwd` is empty, `cwd` as its working directory (nothing but
// async-signal-safe calls between fork and exec). Returns the pid, or -1.
inline pid_t Spawn(const std::string& binary, const std::vector<std::string>& args,
                   const std::string& out_path, const std::string& err_path,
                   const std::string& cwd = "") {
  std::vector<std::string> all{binary};
  all.insert(all.end(), args.begin(), args.end());
  std::vector<char*> argv;
  for (std::string& a : all) argv.push_back(a.data());
  argv.push_back(nullptr);
  const bool one_file = out_path == err_path;
  const pid_t pid = fork();
  if (pid == 0) {
    const int in = open("/dev/null", O_RDONLY);
    const int out = open(out_path.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0644);
    const int err = one_file ? out : open(err_path.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0644);
    if (in >= 0) dup2(in, STDIN_FILENO);
    if (out >= 0) dup2(out, STDOUT_FILENO);
    if (err >= 0) dup2(err, STDERR_FILENO);
    if (!cwd.empty() && chdir(cwd.c_str()) != 0) _exit(126);
    execv(binary.c_str(), argv.data());
    _exit(127);
  }
  return pid;
}

// Waits at most `timeout` for `pid`; true (and its wait status) when it ended.
inline bool WaitFor(pid_t pid, std::chrono::milliseconds timeout, int* status) {
  const auto deadline = std::chrono::steady_clock::now() + timeout;
  while (true) {
    const pid_t r = waitpid(pid, status, WNOHANG);
    if (r == pid || (r < 0 && errno == ECHILD)) return true;
    if (std::chrono::steady_clock::now() >= deadline) return false;
    std::this_thread::sleep_for(std::chrono::milliseconds(20));
  }
}

// `wxroute ARGS` as a child process: started at construction, waited for with a bound, killed
// by the destructor when still running.
class CliProcess {
 public:
  explicit CliProcess(const std::vector<std::string>& args) {
    const std::string base = UniqueTempPath("wxroute_cli");
    out_path_ = base + ".out";
    err_path_ = base + ".err";
    pid_ = Spawn(WXROUTE_CLI_PATH, args, out_path_, err_path_);
  }
  explicit CliProcess(const std::string& args) : CliProcess(SplitArgs(args)) {}
  ~CliProcess() {
    if (pid_ > 0) {
      kill(pid_, SIGKILL);
      int status = 0;
      WaitFor(pid_, std::chrono::seconds(10), &status);
    }
    std::remove(out_path_.c_str());
    std::remove(err_path_.c_str());
  }
  CliProcess(const CliProcess&) = delete;
  CliProcess& operator=(const CliProcess&) = delete;

  bool Running() {
    if (pid_ <= 0) return false;
    int status = 0;
    if (waitpid(pid_, &status, WNOHANG) == pid_) {
      Reaped(status);
      return false;
    }
    return true;
  }
  // What it has written to stderr so far.
  std::string Stderr() const { return ReadFile(err_path_); }

  // Waits at most `timeout` (then kills it: exit_code kTimedOut).
  CliRun Wait(std::chrono::seconds timeout) {
    if (pid_ > 0) {
      int status = 0;
      if (WaitFor(pid_, timeout, &status)) {
        Reaped(status);
      } else {
        kill(pid_, SIGKILL);
        WaitFor(pid_, std::chrono::seconds(10), &status);
        pid_ = -1;
        exit_code_ = CliRun::kTimedOut;
      }
    }
    CliRun r;
    r.exit_code = exit_code_;
    r.out = ReadFile(out_path_);
    r.err = ReadFile(err_path_);
    return r;
  }

 private:
  void Reaped(int status) {
    pid_ = -1;
    exit_code_ = WIFEXITED(status) ? WEXITSTATUS(status) : -1;
  }
  std::string out_path_, err_path_;
  pid_t pid_ = -1;
  int exit_code_ = -1;
};

// Waits at most 30 s for the port file ("<grpc port> <http port>") of the wxroute-server `*pid`
// started with --port-file. A server that exits first is reaped: *pid becomes -1 and
// *exit_code its exit code (-1 after a signal). The ports stay 0 unless the file was read.
inline void WaitForPortFile(const std::string& port_file, pid_t* pid, int* grpc_port,
                            int* http_port, int* exit_code) {
  for (int i = 0; i < 600 && *pid > 0; ++i) {  // 30 s
    std::ifstream in(port_file);
    if (in >> *grpc_port >> *http_port) return;
    *grpc_port = *http_port = 0;
    int status = 0;
    if (waitpid(*pid, &status, WNOHANG) == *pid) {  // it gave up (a bad flag, ...)
      *pid = -1;
      *exit_code = WIFEXITED(status) ? WEXITSTATUS(status) : -1;
      return;
    }
    usleep(50'000);
  }
}

// Runs `wxroute ARGS` to the end, at most `timeout`.
inline CliRun WxrouteWithin(const std::string& args,
                            std::chrono::seconds timeout = std::chrono::seconds(120)) {
  return CliProcess(args).Wait(timeout);
}

// The real wxroute-server on loopback port 0 in a temporary folder of its own (its run log
// <dir>/runs.db, hence its study store <dir>/studies.db; its log <dir>/server.log), started for
// one test and stopped with SIGTERM. Every wait is bounded.
class ServerProcess {
 public:
  ServerProcess() : ServerProcess(std::vector<std::string>{}) {}
  explicit ServerProcess(const std::vector<std::string>& extra_args) : dir_(tmp_.path()) {
    const std::string port_file = dir_ + "/ports";
    const std::string binary = ServerBinary();
    std::vector<std::string> args{"--grpc-listen", "127.0.0.1:0", "--http-listen",
                                  "127.0.0.1:0",   "--db",        dir_ + "/runs.db",
                                  "--port-file",   port_file};
    args.insert(args.end(), extra_args.begin(), extra_args.end());
    pid_ = Spawn(binary, args, dir_ + "/server.out", log_path());
    WaitForPortFile(port_file, &pid_, &grpc_port_, &http_port_, &exit_code_);
  }
  ~ServerProcess() { Stop(); }  // before tmp_ goes
  ServerProcess(const ServerProcess&) = delete;
  ServerProcess& operator=(const ServerProcess&) = delete;

  int grpc_port() const { return grpc_port_; }
  int http_port() const { return http_port_; }
  std::string address() const { return "127.0.0.1:" + std::to_string(grpc_port_); }
  const std::string& dir() const { return dir_; }
  // The server's own study store (it defaults --study-db to <db dir>/studies.db).
  std::string study_db_path() const { return dir_ + "/studies.db"; }
  std::string log_path() const { return dir_ + "/server.log"; }
  std::string log() const { return ReadFile(log_path()); }
  bool running() const { return pid_ > 0; }
  // The exit code once stopped (-1 after a signal).
  int exit_code() const { return exit_code_; }

  // Sends `signal` and reaps the process (SIGKILL after 30 s if it is still there).
  void Kill(int signal = SIGKILL) {
    if (pid_ <= 0) return;
    kill(pid_, signal);
    int status = 0;
    if (!WaitFor(pid_, std::chrono::seconds(30), &status)) {
      kill(pid_, SIGKILL);
      WaitFor(pid_, std::chrono::seconds(10), &status);
      status = -1;
    }
    exit_code_ = WIFEXITED(status) ? WEXITSTATUS(status) : -1;
    pid_ = -1;
  }
  // SIGTERM: a graceful stop.
  void Stop() { Kill(SIGTERM); }

 private:
  ScopedTempDir tmp_;
  std::string dir_;
  pid_t pid_ = -1;
  int grpc_port_ = 0;
  int http_port_ = 0;
  int exit_code_ = -1;
};

}  // namespace wxroute::testing_support
