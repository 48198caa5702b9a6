// Nothing acknowledged lost in rounds of kill -9 under load, on each backend (issue 15): a real
// wxroute-server process (its run log and study store in a SQLite file, then in a PostgreSQL
// server started here as the tests start it: tests/pg_fixture.h) runs a background study while
// concurrent clients solve routes through REST; every answered solve's run id is recorded; the
// server is killed with SIGKILL mid-load and started again on the same store. Then every
// acknowledged run must be in the run log (GET /v1/runs/{id}), and the study running at the kill
// must resume by itself and end with every (departure, factor, grid) result stored exactly once.
// Prints one line per round and a summary per backend (the figures in bench/RESULTS.md).
//
//   kill_bench [--rounds 3] [--clients 16] [--load-ms 3000] [--min-acked 200]
//              [--backend sqlite|postgresql|both] [--server PATH]
#include <fcntl.h>
#include <httplib.h>
#include <signal.h>
#include <spdlog/spdlog.h>
#include <sys/stat.h>
#include <sys/wait.h>
#include <unistd.h>

#include <atomic>
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <fstream>
#include <memory>
#include <mutex>
#include <set>
#include <string>
#include <thread>
#include <vector>

#include "absl/strings/numbers.h"
#include "absl/strings/str_format.h"
#include "google/protobuf/util/json_util.h"
#include "google/protobuf/util/time_util.h"
#include "nlohmann/json.hpp"
#include "store/study_store.h"
#include "tests/pg_fixture.h"
#include "tests/temp_dir.h"
#include "wxroute/v1/routing.pb.h"

namespace {

using Clock = std::chrono::steady_clock;
using google::protobuf::util::TimeUtil;
using wxroute::store::StudyStore;
using wxroute::testing_support::PostgresServer;
using wxroute::testing_support::ScopedTempDir;

std::string ToJson(const google::protobuf::Message& m) {
  std::string out;
  (void)google::protobuf::util::MessageToJsonString(m, &out);
  return out;
}

// The served benchmark's request: Moorea -> Hiva Oa, ERA-Interim July 2000, d_n 20 nm.
std::string SolveJson() {
  return R"({"start":{"lat":-17.53,"lon":-149.83},"finish":{"lat":-9.80,"lon":-139.03},)"
         R"("departure":"2000-07-01T00:00:00Z","dnNm":20,"datasetId":"tahiti-2000-07",)"
         R"("polarId":"boeck-v2"})";
}

// The round's study: `departures` every 6 h from `minute` past midnight (a new study each round),
// 3 factors on a 3-grid ladder: 9 solves a departure.
constexpr int kFactors = 3, kGrids = 3;
std::string StudyJson(int departures, int minute) {
  wxroute::v1::StudySpec s;
  s.mutable_start()->set_lat(-17.53);
  s.mutable_start()->set_lon(-149.83);
  s.mutable_finish()->set_lat(-9.80);
  s.mutable_finish()->set_lon(-139.03);
  const int64_t from = 962'409'600'000 + int64_t(minute) * 60'000;  // 2000-07-01T00:00Z
  *s.mutable_depart_from() = TimeUtil::MillisecondsToTimestamp(from);
  *s.mutable_depart_to() =
      TimeUtil::MillisecondsToTimestamp(from + int64_t(departures - 1) * 6 * 3'600'000);
  s.set_every_hours(6);
  for (double f : {0.9, 1.0, 1.1}) s.add_factors(f);
  for (double d : {10.0, 15.0, 20.0}) s.add_ladder_nm(d);
  s.set_dataset_id("tahiti-2000-07");
  return ToJson(s);
}

std::string ReadFile(const std::string& path) {
  std::ifstream in(path);
  return std::string(std::istreambuf_iterator<char>(in), {});
}

// wxroute-server as a child process, its log in `dir`.
class Server {
 public:
  Server(const std::string& binary, const std::string& dir, const std::vector<std::string>& store)
      : dir_(dir) {
    const std::string ports = dir + "/ports";
    std::remove(ports.c_str());
    std::vector<std::string> args{
        binary,        "--grpc-listen", "127.0.0.1:0", "--http-listen",  "127.0.0.1:0",
        "--port-file", ports,           "--data-dir",  WXROUTE_DATA_DIR, "--workers",
        "2",           "--drain-ms",    "1000"};
    args.insert(args.end(), store.begin(), store.end());
    std::vector<char*> argv;
    for (std::string& a : args) argv.push_back(a.data());
    argv.push_back(nullptr);
    const std::string log = dir + "/server.log";
    pid_ = fork();
    if (pid_ == 0) {
      const int out = open(log.c_str(), O_WRONLY | O_CREAT | O_APPEND, 0644);
      if (out >= 0) {
        dup2(out, 1);
        dup2(out, 2);
      }
      execv(argv[0], argv.data());
      _exit(127);
    }
    for (int i = 0; i < 600; ++i) {
      std::ifstream in(ports);
      int grpc = 0;
      if (in >> grpc >> http_) return;
      http_ = 0;
      int status = 0;
      if (waitpid(pid_, &status, WNOHANG) == pid_) break;
      usleep(50'000);
    }
    absl::FPrintF(stderr, "the server did not start:\n%s\n", ReadFile(log));
    std::exit(1);
  }
  ~Server() { Kill(SIGTERM); }
  int http_port() const { return http_; }
  std::unique_ptr<httplib::Client> Http() const {
    auto c = std::make_unique<httplib::Client>("127.0.0.1", http_);
    c->set_read_timeout(60);
    c->set_connection_timeout(10);
    return c;
  }
  void Kill(int signal) {
    if (pid_ <= 0) return;
    kill(pid_, signal);
    int status = 0;
    waitpid(pid_, &status, 0);
    pid_ = -1;
  }

 private:
  std::string dir_;
  pid_t pid_ = -1;
  int http_ = 0;
};

struct Round {
  int64_t acked = 0, found = 0, lost = 0, in_flight = 0, failed = 0;
  int64_t stored_at_kill = 0, departures = 0, solves_stored = 0, solves_expected = 0;
  int64_t samples = 0, failed_samples = 0;  // (departure, factor) stored; of those, failed
  bool study_done = false;
  double resume_s = 0;
};

int Run(const std::string& backend, const std::string& binary, int rounds, int clients, int load_ms,
        int64_t min_acked) {
  ScopedTempDir dir("kill_bench_" + backend);
  std::unique_ptr<PostgresServer> pg;
  std::vector<std::string> store_args;
  std::string store_location, password;
  if (backend == "sqlite") {
    store_location = dir.File("studies.db");
    store_args = {"--db", dir.File("runs.db"), "--study-db", store_location};
  } else {
    std::string error;
    pg = PostgresServer::Start(&error);
    if (!pg) {
      absl::FPrintF(stderr, "postgresql: %s\n", error);
      return 1;
    }
    const std::string database = pg->NewDatabase(&error);
    if (database.empty()) {
      absl::FPrintF(stderr, "postgresql: %s\n", error);
      return 1;
    }
    const std::string pwfile = dir.File("db-password");
    std::ofstream(pwfile) << PostgresServer::kPassword << "\n";
    chmod(pwfile.c_str(), 0600);
    store_location = pg->Url(database);
    password = PostgresServer::kPassword;
    // A short lease: the killed process's chunks are taken over within seconds.
    store_args = {"--db", store_location, "--db-password-file", pwfile, "--study-lease-ms", "3000"};
  }
  const int kDepartures = 64;  // 8 chunks of 8
  std::vector<Round> results;
  for (int round = 1; round <= rounds; ++round) {
    Round r;
    r.departures = kDepartures;
    r.solves_expected = int64_t(kDepartures) * kFactors * kGrids;
    auto server = std::make_unique<Server>(binary, dir.path(), store_args);
    // The study, running when the kill comes.
    auto posted =
        server->Http()->Post("/v1/studies", StudyJson(kDepartures, round), "application/json");
    if (!posted || posted->status != 202) {
      absl::FPrintF(stderr, "POST /v1/studies: %s\n", posted ? posted->body : "no answer");
      return 1;
    }
    const std::string study = nlohmann::json::parse(posted->body).value("id", "");
    // Under way before the load: a departure stored (at most a minute).
    for (int i = 0; i < 600; ++i) {
      auto got = server->Http()->Get("/v1/studies/" + study);
      if (got && got->status == 200 &&
          nlohmann::json::parse(got->body)["progress"].value("departuresDone", "0") != "0") {
        break;
      }
      std::this_thread::sleep_for(std::chrono::milliseconds(100));
    }
    // The load: `clients` threads solving, each answered run id recorded.
    std::mutex mu;
    std::vector<std::string> acked;
    std::atomic<int64_t> outstanding{0}, failed{0};
    std::atomic<bool> stop{false};
    std::vector<std::thread> threads;
    const int port = server->http_port();
    for (int c = 0; c < clients; ++c) {
      threads.emplace_back([&] {
        httplib::Client http("127.0.0.1", port);
        http.set_read_timeout(60);
        http.set_connection_timeout(2);
        const std::string body = SolveJson();
        while (!stop.load()) {
          outstanding.fetch_add(1);
          auto res = http.Post("/v1/routes:solve", body, "application/json");
          outstanding.fetch_sub(1);
          if (res && res->status == 200) {
            const std::string id = nlohmann::json::parse(res->body).value("runId", "");
            std::lock_guard lock(mu);
            acked.push_back(id);
          } else {
            failed.fetch_add(1);
            if (!res) std::this_thread::sleep_for(std::chrono::milliseconds(20));
          }
        }
      });
    }
    // At least `load_ms` and `min_acked` answers (at most two minutes).
    const auto load_start = Clock::now();
    while (Clock::now() - load_start < std::chrono::minutes(2)) {
      size_t n;
      {
        std::lock_guard lock(mu);
        n = acked.size();
      }
      if (Clock::now() - load_start >= std::chrono::milliseconds(load_ms) &&
          int64_t(n) >= min_acked) {
        break;
      }
      std::this_thread::sleep_for(std::chrono::milliseconds(10));
    }
    // The kill, mid-load: the requests outstanding now are in flight (not answered: not
    // acknowledged, whatever the server did with them).
    r.in_flight = outstanding.load();
    server->Kill(SIGKILL);
    stop = true;
    for (std::thread& t : threads) t.join();
    r.failed = failed.load();
    {
      auto store = StudyStore::Open(store_location, password);
      if (store.ok()) {
        auto complete = (*store)->CompleteDepartures(study, kFactors);
        if (complete.ok()) r.stored_at_kill = int64_t(complete->size());
      }
    }
    // Started again on the same store.
    const auto restarted = Clock::now();
    server = std::make_unique<Server>(binary, dir.path(), store_args);
    auto http = server->Http();
    r.acked = int64_t(acked.size());
    for (const std::string& id : acked) {
      auto got = http->Get("/v1/runs/" + id);
      if (got && got->status == 200) {
        ++r.found;
      } else {
        ++r.lost;
        absl::FPrintF(stderr, "lost run %s: %s\n", id, got ? got->body : "no answer");
      }
    }
    // The study resumes by itself and ends.
    const auto until = Clock::now() + std::chrono::seconds(600);
    while (Clock::now() < until) {
      auto got = http->Get("/v1/studies/" + study);
      if (got && got->status == 200) {
        const std::string state =
            nlohmann::json::parse(got->body)["progress"].value("state", std::string());
        if (state == "done") {
          r.study_done = true;
          break;
        }
        if (state == "failed" || state == "cancelled") break;
      }
      std::this_thread::sleep_for(std::chrono::milliseconds(100));
    }
    r.resume_s = std::chrono::duration<double>(Clock::now() - restarted).count();
    server->Kill(SIGTERM);
    {
      auto store = StudyStore::Open(store_location, password);
      if (store.ok()) {
        auto n = (*store)->CountSolves(study, kGrids);  // a failed sample: its ladder
        if (n.ok()) r.solves_stored = *n;
        auto samples = (*store)->Load(study);
        std::set<std::pair<int32_t, int32_t>> seen;
        if (samples.ok()) {
          for (const auto& s : *samples) seen.insert({s.departure, s.factor});
          if (seen.size() != samples->size()) r.solves_stored = -1;  // a sample twice
          r.samples = int64_t(seen.size());
          for (const auto& s : *samples) r.failed_samples += s.grids.empty();
        }
      }
    }
    absl::PrintF(
        "%s round %d: acked %d, found %d, lost %d, in flight at the kill %d (failed or "
        "refused %d); study: %d of %d departures stored at the kill, resumed and done %s "
        "%.1f s after the restart, %d of %d solves stored (%d of %d samples, each once; %d "
        "stored as failed solves)\n",
        backend, round, r.acked, r.found, r.lost, r.in_flight, r.failed, r.stored_at_kill,
        kDepartures, r.study_done ? "yes" : "NO", r.resume_s, r.solves_stored, r.solves_expected,
        r.samples, kDepartures * kFactors, r.failed_samples);
    std::fflush(stdout);
    results.push_back(r);
  }
  int64_t acked = 0, lost = 0;
  bool ok = true;
  for (const Round& r : results) {
    acked += r.acked;
    lost += r.lost;
    ok = ok && r.lost == 0 && r.study_done && r.solves_stored == r.solves_expected &&
         r.samples == r.departures * kFactors;
  }
  absl::PrintF("%s: %d rounds, %d acknowledged, %d lost; studies %s\n", backend, rounds, acked,
               lost, ok ? "all resumed, every result once" : "NOT ALL RESUMED OR COMPLETE");
  return ok ? 0 : 2;
}

}  // namespace

int main(int argc, char** argv) {
  spdlog::set_level(spdlog::level::warn);
  signal(SIGPIPE, SIG_IGN);
  int rounds = 3, clients = 16, load_ms = 3000, min_acked = 200;
  std::string backend = "both", binary = WXROUTE_SERVER_PATH;
  // A whole number in [lo, hi], or false.
  auto number = [](const std::string& text, int lo, int hi, int* out) {
    int v = 0;
    if (!absl::SimpleAtoi(text, &v) || v < lo || v > hi) return false;
    *out = v;
    return true;
  };
  for (int i = 1; i < argc; i += 2) {
    const std::string flag = argv[i], value = i + 1 < argc ? argv[i + 1] : "";
    bool ok = true;
    if (i + 1 >= argc) {
      ok = false;  // a flag without its value
    } else if (flag == "--rounds") {
      ok = number(value, 1, 100, &rounds);
    } else if (flag == "--clients") {
      ok = number(value, 1, 256, &clients);
    } else if (flag == "--min-acked") {
      ok = number(value, 0, 1'000'000, &min_acked);
    } else if (flag == "--load-ms") {
      ok = number(value, 100, 600'000, &load_ms);
    } else if (flag == "--backend") {
      ok = value == "sqlite" || value == "postgresql" || value == "both";
      if (ok) backend = value;
    } else if (flag == "--server") {
      binary = value;
    } else {
      ok = false;
    }
    if (!ok) {
      absl::FPrintF(
          stderr,
          "flag or value not allowed: %s %s; allowed: --rounds 1-100, --clients 1-256, "
          "--load-ms 100-600000, --min-acked 0-1000000, --backend sqlite|postgresql|both, "
          "--server PATH\n",
          flag, value);
      return 1;
    }
  }
  absl::PrintF(
      "kill_bench: %d rounds per backend, %d clients solving d_n 20 through REST, "
      "SIGKILL after %d ms of load and %d answers at least, a study under way\n",
      rounds, clients, load_ms, min_acked);
  absl::PrintF("load average at the start: %s", ReadFile("/proc/loadavg"));
  int rc = 0;
  if (backend != "postgresql")
    rc = std::max(rc, Run("sqlite", binary, rounds, clients, load_ms, min_acked));
  if (backend != "sqlite")
    rc = std::max(rc, Run("postgresql", binary, rounds, clients, load_ms, min_acked));
  absl::PrintF("load average at the end: %s", ReadFile("/proc/loadavg"));
  return rc;
}
