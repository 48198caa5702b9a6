// Replicas on one PostgreSQL database (tests/pg_fixture.h): real wxroute-server processes on
// loopback port 0 sharing a real PostgreSQL server. A run written through one is read through
// the other; the database restarted under load makes solves fail cleanly with UNAVAILABLE, loses
// nothing acknowledged, and the servers reconnect by themselves; the password (from
// --db-password-file) never reaches a log. Studies across replicas (leases on chunks of
// departures): a study whose replica is killed with -9 is finished by the other with every result
// stored once, and a cancel through one replica stops the other's work.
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
#include <sstream>
#include <string>
#include <thread>
#include <vector>

#include "google/protobuf/util/time_util.h"
#include "nlohmann/json.hpp"
#include "tests/http_client.h"
#include "tests/pg_fixture.h"
#include "tests/process_support.h"
#include "tests/server_test_support.h"
#include "tests/wait_until.h"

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
  PgServer(const std::string& url, const std::string& password_file,
           const std::vector<std::string>& extra = {})
      : tmp_("pgserver"), dir_(tmp_.path()) {
    const std::string binary = testing_support::ServerBinary();
    const std::string port_file = dir_ + "/ports";
    std::vector<std::string> args{
        "--grpc-listen",      "127.0.0.1:0", "--http-listen", "127.0.0.1:0", "--db",      url,
        "--db-password-file", password_file, "--port-file",   port_file,     "--workers", "2",
        "--drain-ms",         "1000"};
    args.insert(args.end(), extra.begin(), extra.end());
    pid_ = testing_support::Spawn(binary, args, log_path(), log_path(), dir_);
    int exit_code = 0;
    testing_support::WaitForPortFile(port_file, &pid_, &grpc_port_, &http_port_, &exit_code);
  }
  ~PgServer() { Kill(SIGTERM); }
  PgServer(const PgServer&) = delete;
  PgServer& operator=(const PgServer&) = delete;

  bool running() const { return pid_ > 0 && http_port_ > 0; }
  std::string log_path() const { return dir_ + "/server.log"; }
  std::string log() const { return testing_support::ReadFile(log_path()); }
  std::unique_ptr<httplib::Client> Http() const {
    return testing_support::LoopbackHttpClient(http_port_, 60);
  }
  // The value of a metric line starting with `prefix` (then a space), -1 when absent.
  double Metric(const std::string& prefix) const {
    auto r = Http()->Get("/metrics");
    if (!r) return -1;
    std::istringstream in(r->body);
    std::string line;
    while (std::getline(in, line)) {
      if (line.rfind(prefix + " ", 0) == 0) return std::stod(line.substr(prefix.size()));
    }
    return -1;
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
  std::unique_ptr<PgServer> StartServer(const std::vector<std::string>& extra = {}) {
    auto s = std::make_unique<PgServer>(pg_->Url(database_), password_file_, extra);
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

std::string TahitiStudyJson(int departures) { return ToJson(TahitiStudy(departures)); }

// A short lease, so that a dead replica's chunks are taken over within seconds.
const std::vector<std::string> kShortLease{"--study-lease-ms", "2000"};
constexpr const char* kSolved = "wxroute_study_departures_total{source=\"solved\"}";

// Polls `done` every 50 ms until it holds or `seconds` pass.
bool WaitUntil(const std::function<bool()>& done, int seconds) {
  return testing_support::WaitUntil(done, std::chrono::seconds(seconds),
                                    std::chrono::milliseconds(50));
}

nlohmann::json GetStudy(const PgServer& server, const std::string& id) {
  auto r = server.Http()->Get("/v1/studies/" + id);
  if (!r || r->status != 200) return nlohmann::json::object();
  return nlohmann::json::parse(r->body, nullptr, false);
}

std::string StudyState(const PgServer& server, const std::string& id) {
  const nlohmann::json j = GetStudy(server, id);
  if (!j.is_object() || !j.contains("progress")) return "";
  return j["progress"].value("state", "");
}

TEST_F(ServerPostgresTest, AStudyWhoseReplicaIsKilledIsFinishedByAnotherWithEachResultOnce) {
  const int kDepartures = 40;  // 5 chunks of 8
  auto a = StartServer(kShortLease);
  ASSERT_TRUE(a->running());
  auto posted = a->Http()->Post("/v1/studies", TahitiStudyJson(kDepartures), "application/json");
  ASSERT_TRUE(posted);
  ASSERT_EQ(posted->status, 202) << posted->body;
  const std::string id = nlohmann::json::parse(posted->body).value("id", "");
  ASSERT_EQ(id.size(), 32u) << posted->body;
  const std::string rows_sql =
      absl::StrCat("SELECT count(*) FROM study_results WHERE study_id = '", id, "'");
  // Some results stored by A, then A killed midway.
  ASSERT_TRUE(WaitUntil([&] { return a->Metric(kSolved) >= 3; }, 120)) << a->log();
  a->Kill(SIGKILL);
  const int64_t rows_at_kill = std::stoll(pg_->Query(database_, rows_sql));
  const std::string complete_sql =
      absl::StrCat("SELECT count(*) FROM (SELECT departure FROM study_results WHERE study_id = '",
                   id, "' GROUP BY departure HAVING count(DISTINCT factor) = 3) AS c");
  const int64_t complete_at_kill = std::stoll(pg_->Query(database_, complete_sql));
  ASSERT_GE(complete_at_kill, 3);
  ASSERT_LT(complete_at_kill, kDepartures) << "the study finished before A was killed";
  // A's chunk is still leased to it (until the lease runs out), the study still running.
  EXPECT_EQ(pg_->Query(database_, absl::StrCat("SELECT state FROM studies WHERE id = '", id, "'")),
            "running");

  // B finishes it: its unclaimed chunks at once, A's once A's lease has expired.
  auto b = StartServer(kShortLease);
  ASSERT_TRUE(b->running());
  ASSERT_TRUE(WaitUntil([&] { return StudyState(*b, id) == "done"; }, 240))
      << GetStudy(*b, id).dump() << "\n"
      << b->log();
  const nlohmann::json done = GetStudy(*b, id);
  EXPECT_EQ(done["progress"].value("departuresDone", ""), std::to_string(kDepartures));
  // Every (departure, factor, grid) once: 40 x 3 x 5 rows, none twice, and B solved exactly the
  // departures A had not stored.
  EXPECT_EQ(pg_->Query(database_, rows_sql), std::to_string(kDepartures * 3 * 5));
  EXPECT_EQ(
      pg_->Query(database_, absl::StrCat("SELECT count(*) FROM (SELECT DISTINCT departure, factor, "
                                         "grid FROM study_results WHERE study_id = '",
                                         id, "') AS d")),
      std::to_string(kDepartures * 3 * 5));
  EXPECT_EQ(b->Metric(kSolved), kDepartures - complete_at_kill);
  EXPECT_GT(rows_at_kill, 0);
  // Every chunk finished, and the state "done" in the database too.
  EXPECT_EQ(pg_->Query(database_, absl::StrCat("SELECT count(*) FROM study_leases WHERE "
                                               "study_id = '",
                                               id, "' AND NOT done")),
            "0");
  EXPECT_EQ(pg_->Query(database_, absl::StrCat("SELECT state FROM studies WHERE id = '", id, "'")),
            "done");
}

TEST_F(ServerPostgresTest, ACancelThroughOneReplicaStopsTheOthersWork) {
  auto a = StartServer(kShortLease);
  auto b = StartServer(kShortLease);
  ASSERT_TRUE(a->running() && b->running());
  auto posted = a->Http()->Post("/v1/studies", TahitiStudyJson(400), "application/json");
  ASSERT_TRUE(posted);
  ASSERT_EQ(posted->status, 202) << posted->body;
  const std::string id = nlohmann::json::parse(posted->body).value("id", "");
  // Visible through B as running, with A's results counted.
  ASSERT_TRUE(WaitUntil([&] { return a->Metric(kSolved) >= 2; }, 120)) << a->log();
  EXPECT_EQ(StudyState(*b, id), "running");
  auto cancelled = b->Http()->Post("/v1/studies/" + id + ":cancel", "", "application/json");
  ASSERT_TRUE(cancelled);
  EXPECT_EQ(cancelled->status, 200) << cancelled->body;
  EXPECT_EQ(nlohmann::json::parse(cancelled->body)["progress"].value("state", ""), "cancelled");
  // A stops within a lease period (2 s; generous deadline): its background run ends (it then
  // reports the stored state) and it holds no live lease on the study.
  ASSERT_TRUE(WaitUntil([&] { return StudyState(*a, id) == "cancelled"; }, 60)) << a->log();
  const std::string live_sql =
      absl::StrCat("SELECT count(*) FROM study_leases WHERE study_id = '", id,
                   "' AND NOT done AND expires_unix_ms > (extract(epoch from clock_timestamp()) * "
                   "1000)::bigint");
  ASSERT_TRUE(WaitUntil([&] { return pg_->Query(database_, live_sql) == "0"; }, 60));
  const double a_solved = a->Metric(kSolved);
  const std::string rows_sql =
      absl::StrCat("SELECT count(*) FROM study_results WHERE study_id = '", id, "'");
  const std::string rows = pg_->Query(database_, rows_sql);
  EXPECT_LT(std::stoll(rows), 400 * 3 * 5) << "the study finished before the cancel";
  // Nothing more is solved by either replica once the leases are gone: another study, solved
  // through A, completes while the cancelled one's results stay as they were.
  auto hop = a->Http()->Post("/v1/routes:solve", HopJson(), "application/json");
  ASSERT_TRUE(hop);
  EXPECT_EQ(hop->status, 200);
  EXPECT_EQ(a->Metric(kSolved), a_solved);
  EXPECT_EQ(pg_->Query(database_, rows_sql), rows);
  EXPECT_EQ(pg_->Query(database_, absl::StrCat("SELECT state FROM studies WHERE id = '", id, "'")),
            "cancelled");
}

// The lease period is bounded: a server given one outside 1 s to 1 h does not start, and says
// which setting and what is allowed (checked before any database is reached).
TEST(ServerStudyLease, OutOfRangeIsRefusedNamingIt) {
  testing_support::ScopedTempDir tmp("lease");
  const std::string password_file = tmp.File("pw");
  std::ofstream(password_file) << "unused\n";
  for (const char* bad : {"999", "3600001", "-5"}) {
    PgServer server("postgresql://wxroute@127.0.0.1:1/none", password_file,
                    {"--study-lease-ms", bad});
    EXPECT_FALSE(server.running()) << bad;
    EXPECT_THAT(server.log(), HasSubstr("study_lease_ms")) << bad;
    EXPECT_THAT(server.log(), HasSubstr("allowed 1000-3600000")) << bad;
  }
}

}  // namespace
}  // namespace wxroute::server
