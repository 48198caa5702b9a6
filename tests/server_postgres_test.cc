// Replicas on one PostgreSQL database (tests/pg_fixture.h): real wxroute-server processes on
// loopback port 0 sharing a real PostgreSQL server. A run written through one is read through
// the other; the database restarted under load makes solves fail cleanly with UNAVAILABLE, loses
// nothing acknowledged, and the servers reconnect by themselves; the password (from
// --db-password-file) never reaches a log.
#include <fcntl.h>
#include <gmock/gmock.h>
#include <gtest/gtest.h>
#include <httplib.h>
#include <sys/stat.h>
#include <sys/wait.h>
#include <unistd.h>

#include <atomic>
#include <chrono>
#include <fstream>
#include <map>
#include <mutex>
#include <set>
#include <string>
#include <thread>
#include <vector>

#include "nlohmann/json.hpp"
#include "tests/pg_fixture.h"
#include "tests/process_support.h"
#include "tests/server_test_support.h"

namespace wxroute::server {
namespace {

using ::testing::HasSubstr;
using ::testing::Not;
using testing_support::PostgresServer;

// A 40 nm hop in open sea in a uniform wind: a few ms of solving.
std::string HopJson() {
  return ToJson(Route(-20.0, -150.0, -19.5, -149.4, 5, "uniform:tws=12,twd=90"));
}

// wxroute-server as a child process in a directory of its own (its working directory too), its
// run log and study store in PostgreSQL, the password read from a file.
class PgServer {
 public:
  PgServer(const std::string& url, const std::string& password_file)
      : tmp_("pgserver"), dir_(tmp_.path()) {
    std::string binary = WXROUTE_CLI_PATH;
    binary.replace(binary.rfind("client/wxroute"), std::string("client/wxroute").size(),
                   "server/wxroute-server");
    const std::string port_file = dir_ + "/ports";
    std::vector<std::string> args{
        binary, "--grpc-listen",      "127.0.0.1:0", "--http-listen", "127.0.0.1:0", "--db",
        url,    "--db-password-file", password_file, "--port-file",   port_file,     "--workers",
        "2",    "--drain-ms",         "1000"};
    std::vector<char*> argv;
    for (std::string& a : args) argv.push_back(a.data());
    argv.push_back(nullptr);
    const std::string log = log_path();
    pid_ = fork();
    if (pid_ == 0) {
      const int out = open(log.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0644);
      if (out >= 0) {
        dup2(out, 1);
        dup2(out, 2);
      }
      if (chdir(dir_.c_str()) != 0) _exit(126);
      execv(argv[0], argv.data());
      _exit(127);
    }
    for (int i = 0; i < 600 && pid_ > 0; ++i) {  // 30 s
      std::ifstream in(port_file);
      if (in >> grpc_port_ >> http_port_) break;
      grpc_port_ = http_port_ = 0;
      int status = 0;
      if (waitpid(pid_, &status, WNOHANG) == pid_) {
        pid_ = -1;
        break;
      }
      usleep(50'000);
    }
  }
  ~PgServer() { Kill(SIGTERM); }
  PgServer(const PgServer&) = delete;
  PgServer& operator=(const PgServer&) = delete;

  bool running() const { return pid_ > 0 && http_port_ > 0; }
  std::string log_path() const { return dir_ + "/server.log"; }
  std::string log() const { return testing_support::ReadFile(log_path()); }
  std::unique_ptr<httplib::Client> Http() const {
    auto c = std::make_unique<httplib::Client>("127.0.0.1", http_port_);
    c->set_read_timeout(60);
    c->set_connection_timeout(10);
    return c;
  }
  void Kill(int signal) {
    if (pid_ <= 0) return;
    kill(pid_, signal);
    int status = 0;
    if (!testing_support::WaitFor(pid_, std::chrono::seconds(30), &status)) {
      kill(pid_, SIGKILL);
      testing_support::WaitFor(pid_, std::chrono::seconds(10), &status);
    }
    pid_ = -1;
  }

 private:
  testing_support::ScopedTempDir tmp_;
  std::string dir_;
  pid_t pid_ = -1;
  int grpc_port_ = 0;
  int http_port_ = 0;
};

class ServerPostgresTest : public ::testing::Test {
 protected:
  void SetUp() override {
    if (const std::string why = PostgresServer::SkipReason(); !why.empty()) GTEST_SKIP() << why;
    std::string error;
    pg_ = PostgresServer::Shared(&error);
    ASSERT_NE(pg_, nullptr) << error;
    database_ = pg_->NewDatabase(&error);
    ASSERT_FALSE(database_.empty()) << error;
    password_file_ = tmp_.File("db-password");
    std::ofstream(password_file_) << PostgresServer::kPassword << "\n";
    chmod(password_file_.c_str(), 0600);
  }
  std::unique_ptr<PgServer> StartServer() {
    auto s = std::make_unique<PgServer>(pg_->Url(database_), password_file_);
    EXPECT_TRUE(s->running()) << s->log();
    return s;
  }

  testing_support::ScopedTempDir tmp_;
  PostgresServer* pg_ = nullptr;
  std::string database_;
  std::string password_file_;
};

TEST_F(ServerPostgresTest, ARunWrittenThroughOneReplicaIsReadThroughTheOther) {
  auto a = StartServer();
  auto b = StartServer();
  ASSERT_TRUE(a->running() && b->running());
  auto ha = a->Http();
  auto hb = b->Http();
  auto solved = ha->Post("/v1/routes:solve", HopJson(), "application/json");
  ASSERT_TRUE(solved);
  ASSERT_EQ(solved->status, 200) << solved->body;
  const std::string id = nlohmann::json::parse(solved->body).value("runId", "");
  ASSERT_EQ(id.size(), 32u) << solved->body;
  auto got = hb->Get("/v1/runs/" + id);
  ASSERT_TRUE(got);
  ASSERT_EQ(got->status, 200) << got->body;
  const nlohmann::json run = nlohmann::json::parse(got->body);
  EXPECT_EQ(run.value("id", ""), id);
  EXPECT_EQ(run.value("method", ""), "SolveRoute");
  EXPECT_EQ(run.value("statusCode", ""), "OK");
  // And the other way round, in the list.
  auto solved_b = hb->Post("/v1/routes:solve", HopJson(), "application/json");
  ASSERT_TRUE(solved_b);
  ASSERT_EQ(solved_b->status, 200);
  const std::string id_b = nlohmann::json::parse(solved_b->body).value("runId", "");
  auto listed = ha->Get("/v1/runs?pageSize=1000");
  ASSERT_TRUE(listed);
  EXPECT_THAT(listed->body, HasSubstr(id));
  EXPECT_THAT(listed->body, HasSubstr(id_b));

  // Both logged where their run log is, without the password.
  for (const std::string& log : {a->log(), b->log()}) {
    EXPECT_THAT(log, HasSubstr("postgresql://wxroute@127.0.0.1:"));
    EXPECT_THAT(log, Not(HasSubstr(PostgresServer::kPassword)));
  }
}

TEST_F(ServerPostgresTest, DatabaseRestartedMidLoadFailsCleanlyAndLosesNothing) {
  auto a = StartServer();
  auto b = StartServer();
  ASSERT_TRUE(a->running() && b->running());
  std::mutex mu;
  std::vector<std::string> acknowledged;  // run ids of solves answered 200
  std::map<int, int> failures;            // HTTP status -> count
  std::atomic<bool> stop{false};
  std::vector<std::thread> clients;
  for (int t = 0; t < 4; ++t) {
    clients.emplace_back([&, t] {
      auto http = (t % 2 == 0 ? a : b)->Http();
      const std::string body = HopJson();
      while (!stop.load()) {
        auto r = http->Post("/v1/routes:solve", body, "application/json");
        std::lock_guard<std::mutex> lock(mu);
        if (r && r->status == 200) {
          acknowledged.push_back(nlohmann::json::parse(r->body).value("runId", ""));
        } else {
          ++failures[r ? r->status : -1];
        }
      }
    });
  }
  auto count = [&] {
    std::lock_guard<std::mutex> lock(mu);
    return acknowledged.size();
  };
  auto wait_for_more = [&](size_t than) {
    for (int i = 0; i < 3000 && count() < than + 40; ++i) {
      std::this_thread::sleep_for(std::chrono::milliseconds(10));
    }
    return count() >= than + 40;
  };
  ASSERT_TRUE(wait_for_more(0));
  pg_->Stop();
  std::this_thread::sleep_for(std::chrono::milliseconds(500));
  const size_t during = count();
  std::this_thread::sleep_for(std::chrono::milliseconds(500));
  EXPECT_EQ(count(), during) << "solves were acknowledged while the database was down";
  std::string error;
  ASSERT_TRUE(pg_->Restart(&error)) << error;
  EXPECT_TRUE(wait_for_more(count())) << "the servers did not reconnect";
  stop = true;
  for (std::thread& t : clients) t.join();

  // Every failure was a clean 503 (UNAVAILABLE), and there were some.
  EXPECT_GT(failures[503], 0);
  for (const auto& [status, n] : failures) {
    EXPECT_EQ(status, 503) << n << " solves ended otherwise";
  }
  // Every acknowledged run is stored, and readable through either replica.
  auto ha = a->Http();
  auto hb = b->Http();
  for (size_t i = 0; i < acknowledged.size(); ++i) {
    auto r = (i % 2 == 0 ? hb : ha)->Get("/v1/runs/" + acknowledged[i]);
    ASSERT_TRUE(r);
    EXPECT_EQ(r->status, 200) << acknowledged[i] << ": " << r->body;
  }
  EXPECT_EQ(std::set<std::string>(acknowledged.begin(), acknowledged.end()).size(),
            acknowledged.size());
  EXPECT_THAT(a->log(), Not(HasSubstr(PostgresServer::kPassword)));
}

}  // namespace
}  // namespace wxroute::server
