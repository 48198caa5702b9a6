// A temporary directory of the test's own: made by mkdtemp under the test temp directory
// (testing::TempDir(): $TEST_TMPDIR, else $TMPDIR, else /tmp), named after the running test,
// removed with everything in it when the object goes. Tests never write fixed names in the
// shared temporary directory: CTest runs them in parallel (ctest -j), and another user's
// leftover file of the same name in a sticky /tmp cannot be opened even by root
// (fs.protected_regular).
#pragma once

#include <gtest/gtest.h>
#include <stdlib.h>
#include <unistd.h>

#include <algorithm>
#include <cctype>
#include <cerrno>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <stdexcept>
#include <string>
#include <string_view>
#include <vector>

namespace wxroute::testing_support {

class ScopedTempDir {
 public:
  // "wxroute_<stem>_XXXXXX"; the stem defaults to <suite>_<test> of the running test.
  explicit ScopedTempDir(std::string_view stem = "") {
    std::string name(stem.empty() ? RunningTestName() : std::string(stem));
    std::replace_if(
        name.begin(), name.end(),
        [](char c) { return !(std::isalnum(static_cast<unsigned char>(c)) || c == '_'); }, '_');
    if (name.size() > 80) name.resize(80);
    std::string base = ::testing::TempDir();
    if (base.empty()) base = "/tmp/";
    if (base.back() != '/') base += '/';
    std::string pattern = base + "wxroute_" + name + "_XXXXXX";
    std::vector<char> buffer(pattern.begin(), pattern.end());
    buffer.push_back('\0');
    if (mkdtemp(buffer.data()) == nullptr) {
      // Thrown, not aborted: GoogleTest reports it as this test's failure, naming the cause.
      throw std::runtime_error("mkdtemp(" + pattern + ") failed: " + std::strerror(errno));
    }
    path_ = buffer.data();
    owner_ = getpid();
  }
  ~ScopedTempDir() {
    if (getpid() != owner_) return;  // a forked child leaves its parent's directory alone
    std::error_code ec;
    std::filesystem::remove_all(path_, ec);
  }
  ScopedTempDir(const ScopedTempDir&) = delete;
  ScopedTempDir& operator=(const ScopedTempDir&) = delete;

  const std::string& path() const { return path_; }
  // <dir>/<name> (not created).
  std::string File(std::string_view name) const { return path_ + "/" + std::string(name); }

 private:
  static std::string RunningTestName() {
    const ::testing::TestInfo* info = ::testing::UnitTest::GetInstance()->current_test_info();
    if (info == nullptr) return "test";
    return std::string(info->test_suite_name()) + "_" + info->name();
  }

  std::string path_;
  pid_t owner_ = -1;
};

// The whole content of a file ("" when it cannot be read).
inline std::string ReadFile(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  return std::string(std::istreambuf_iterator<char>(in), {});
}

// Writes `text` to `path`, replacing it (a failure fails the test).
inline void WriteTextFile(const std::string& path, const std::string& text) {
  std::ofstream out(path, std::ios::binary | std::ios::trunc);
  out << text;
  out.close();
  EXPECT_TRUE(out.good()) << "could not write " << path;
}

// One directory for the whole test process, removed at exit. Under CTest every test case runs in
// its own process (gtest_discover_tests), so this is still a directory per test; helpers that
// hand out file names outside any one test (process_support.h) use it.
inline const ScopedTempDir& ProcessTempDir() {
  static const ScopedTempDir dir("process_" + std::to_string(getpid()));
  return dir;
}

}  // namespace wxroute::testing_support
