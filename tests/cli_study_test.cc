// `wxroute study` as a user runs it: in process and spread over real wxroute-server processes on
// loopback, a server killed in the middle, shards and resume, show, and bad input. The stores
// (the client's --store and each server's <dir>/studies.db) are read with StudyStore.
#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <chrono>
#include <csignal>
#include <filesystem>
#include <map>
#include <regex>
#include <set>
#include <string>
#include <thread>
#include <tuple>
#include <vector>

#include "core/study/study.h"
#include "store/study_store.h"
#include "tests/process_support.h"

namespace {

using testing::HasSubstr;
using wxroute::StudySample;
using wxroute::store::StudyStore;
using wxroute::testing_support::CliProcess;
using wxroute::testing_support::CliRun;
using wxroute::testing_support::ReadFile;
using wxroute::testing_support::ScopedTempDir;
using wxroute::testing_support::ServerProcess;
using wxroute::testing_support::StudyIdFrom;
using wxroute::testing_support::WxrouteWithin;
using namespace std::chrono_literals;

// Moorea -> Hiva Oa on the tahiti-2000-07 reanalysis, from 2000-07-01T00:00Z.
const std::string kStudy =
    "study --from -17.53,-149.83 --to -9.8,-139.03 --weather tahiti-2000-07 --polar boeck-v2 "
    "--depart-from 2000-07-01T00:00Z";

std::unique_ptr<StudyStore> OpenStore(const std::string& path) {
  auto store = StudyStore::Open(path);
  EXPECT_TRUE(store.ok()) << path << ": " << store.status();
  return store.ok() ? std::move(*store) : nullptr;
}

std::vector<StudySample> LoadSamples(const std::string& path, const std::string& id) {
  auto store = OpenStore(path);
  if (!store) return {};
  auto samples = store->Load(id);
  EXPECT_TRUE(samples.ok()) << samples.status();
  return samples.ok() ? *samples : std::vector<StudySample>{};
}

// Voyage hours by (departure, factor, grid); +inf for a grid without a route.
using Hours = std::map<std::tuple<int32_t, int32_t, size_t>, double>;
Hours VoyageHours(const std::vector<StudySample>& samples) {
  Hours out;
  for (const StudySample& s : samples) {
    for (size_t g = 0; g < s.grids.size(); ++g) {
      out[{s.departure, s.factor, g}] = s.grids[g].voyage_hours;
    }
  }
  return out;
}

// Every (departure, factor) once, each with `grids` grids and no error.
void ExpectComplete(const std::vector<StudySample>& samples, int departures, int factors,
                    size_t grids) {
  EXPECT_EQ(samples.size(), size_t(departures * factors));
  std::set<std::pair<int32_t, int32_t>> seen;
  for (const StudySample& s : samples) {
    EXPECT_TRUE(seen.insert({s.departure, s.factor}).second)
        << "departure " << s.departure << " factor " << s.factor << " twice";
    EXPECT_EQ(s.grids.size(), grids) << "departure " << s.departure << " factor " << s.factor;
    EXPECT_EQ(s.error, "") << "departure " << s.departure << " factor " << s.factor;
    EXPECT_GE(s.departure, 0);
    EXPECT_LT(s.departure, departures);
    EXPECT_GE(s.factor, 0);
    EXPECT_LT(s.factor, factors);
  }
}

size_t CsvRows(const std::string& path) {  // lines after the header
  const std::string text = ReadFile(path);
  size_t lines = 0;
  for (char c : text) lines += c == '\n';
  return lines > 0 ? lines - 1 : 0;
}

std::string Servers(const std::vector<const ServerProcess*>& servers) {
  std::string out;
  for (const ServerProcess* s : servers) out += " --server " + s->address();
  return out;
}

// 4 departures (00Z to 18Z) x 3 factors x 5 grids (the default ladder 10, 12.5, 15, 17.5, 20 nm)
// = 60 solves.
const std::string kSmall = kStudy + " --depart-to 2000-07-01T18:00Z --every 6h --factors 0.9,1,1.1";

TEST(CliStudy, LocalStudyShowsProgressStatisticsAndWritesTheFiles) {
  const ScopedTempDir tmp;  // this test's folder
  const std::string dir = tmp.path();
  const CliRun r = WxrouteWithin(kSmall + " --local --parallel 2 --out " + dir + "/out --store " +
                                 dir + "/s.db");
  ASSERT_EQ(r.exit_code, 0) << r.err;
  const std::string id = StudyIdFrom(r.err);
  ASSERT_EQ(id.size(), 32u) << r.err;
  EXPECT_THAT(r.err, HasSubstr("4 departures x 3 factors x 5 grids; 4 departures to solve"));
  // The progress bar (not a terminal here: a line per 10 %).
  EXPECT_TRUE(std::regex_search(r.err, std::regex(R"(\[#+ *\] \d+/60 solves .*ETA)"))) << r.err;
  EXPECT_THAT(r.err, HasSubstr("60/60 solves 100.0%"));
  // The discretisation and the study's own error bars (least squares over the five grids), next
  // to the Celik columns.
  EXPECT_THAT(r.out, HasSubstr("converging lattice, hull arcs, 5 grids (10,12.5,15,17.5,20 nm), "
                               "error bars: least squares"));
  EXPECT_THAT(r.out, HasSubstr("mean U h   U %"));
  EXPECT_THAT(r.out, HasSubstr("error bar U at P = 1.00 over 4 departures"));
  EXPECT_THAT(r.out, HasSubstr("samples without an error bar: "));
  EXPECT_TRUE(std::regex_search(r.out, std::regex(R"(classes: \d+ [a-z_0-9]+)"))) << r.out;
  // The statistics table.
  EXPECT_THAT(r.out, HasSubstr("study " + id + ": 12 of 12 samples (0 failed)"));
  EXPECT_THAT(r.out, HasSubstr("mean V_t h"));
  for (const char* f : {"  0.900     4", "  1.000     4", "  1.100     4"}) {
    EXPECT_THAT(r.out, HasSubstr(f));
  }
  EXPECT_THAT(r.out, HasSubstr("GCI at P = 1.00 over 4 departures"));
  EXPECT_THAT(r.out, HasSubstr("wrote 14 files to " + dir + "/out"));
  for (const char* fig :
       {"vt_vs_factor", "nondim_vs_factor", "nondim_sd_vs_factor", "gci_vs_vt", "vt_vs_dn"}) {
    const std::string svg = ReadFile(dir + "/out/" + fig + ".svg");
    EXPECT_THAT(svg, testing::StartsWith("<?xml")) << fig;
    EXPECT_THAT(svg, HasSubstr("<svg")) << fig;
    EXPECT_GT(CsvRows(dir + "/out/" + fig + ".csv"), 0u) << fig;
  }
  EXPECT_EQ(CsvRows(dir + "/out/results.csv"), 4u * 3 * 5);
  EXPECT_THAT(ReadFile(dir + "/out/results.csv"),
              testing::StartsWith("departure,departure_utc,factor,grid,dn_nm,reachable,"));
  EXPECT_EQ(CsvRows(dir + "/out/departures.csv"), 4u);
  EXPECT_EQ(CsvRows(dir + "/out/factors.csv"), 3u);
  EXPECT_THAT(ReadFile(dir + "/out/summary.csv"), HasSubstr("samples_present,12"));
  EXPECT_THAT(ReadFile(dir + "/out/summary.csv"), HasSubstr("estimator,least_squares"));
  EXPECT_THAT(ReadFile(dir + "/out/summary.csv"), HasSubstr("departures_with_bar_analysis,4"));
  EXPECT_THAT(ReadFile(dir + "/out/departures.csv"),
              HasSubstr(",estimator,half_width_hours,bar_fraction,"));
  // The store holds the study.
  auto store = OpenStore(dir + "/s.db");
  ASSERT_TRUE(store);
  auto row = store->Get(id);
  ASSERT_TRUE(row.ok()) << row.status();
  EXPECT_EQ(row->state, "done");
  EXPECT_EQ(row->origin, "client");
  EXPECT_EQ(row->servers, "local");
  EXPECT_EQ(*store->CountSolves(id), 60);
}

TEST(CliStudy, ThroughOneServerEqualsLocal) {
  const ScopedTempDir tmp;  // this test's folder
  const std::string dir = tmp.path();
  ServerProcess server;
  ASSERT_GT(server.grpc_port(), 0) << "wxroute-server did not start\n" << server.log();
  const CliRun served = WxrouteWithin(kSmall + " --server " + server.address() + " --store " + dir +
                                      "/served.db --quiet");
  ASSERT_EQ(served.exit_code, 0) << served.err;
  EXPECT_EQ(served.out, "");  // --quiet
  const CliRun local = WxrouteWithin(kSmall + " --local --store " + dir + "/local.db");
  ASSERT_EQ(local.exit_code, 0) << local.err;
  const std::string id = StudyIdFrom(local.err);
  ASSERT_EQ(id.size(), 32u) << local.err;
  const auto a = LoadSamples(dir + "/served.db", id), b = LoadSamples(dir + "/local.db", id);
  ExpectComplete(a, 4, 3, 5);
  ExpectComplete(b, 4, 3, 5);
  EXPECT_EQ(VoyageHours(a), VoyageHours(b));
  // The server stored what it solved under the same id.
  server.Stop();
  auto own = OpenStore(server.study_db_path());
  ASSERT_TRUE(own);
  EXPECT_EQ(*own->CountSolves(id), 60);
}

TEST(CliStudy, FanOutOverThreeServers) {
  const ScopedTempDir tmp;  // this test's folder
  const std::string dir = tmp.path();
  ServerProcess a, b, c, single;
  for (const ServerProcess* s : {&a, &b, &c, &single}) {
    ASSERT_GT(s->grpc_port(), 0) << "wxroute-server did not start\n" << s->log();
  }
  // 25 departures (every 2 h) x 3 factors on the paper's three grids.
  const std::string study =
      kStudy + " --depart-to 2000-07-03T00:00Z --every 2h --factors 0.9,1,1.1 --ladder 10,15,20";
  const CliRun fan = WxrouteWithin(study + Servers({&a, &b, &c}) + " --parallel 3 --store " + dir +
                                   "/fan.db --out " + dir + "/fan");
  ASSERT_EQ(fan.exit_code, 0) << fan.err;
  const std::string id = StudyIdFrom(fan.err);
  ASSERT_EQ(id.size(), 32u) << fan.err;
  EXPECT_THAT(fan.err, HasSubstr("25 departures to solve on " + a.address() + "," + b.address() +
                                 "," + c.address()));
  EXPECT_THAT(fan.err, HasSubstr("departures solved per server: "));
  const CliRun one =
      WxrouteWithin(study + " --server " + single.address() + " --store " + dir + "/one.db");
  ASSERT_EQ(one.exit_code, 0) << one.err;
  const auto fanned = LoadSamples(dir + "/fan.db", id), alone = LoadSamples(dir + "/one.db", id);
  ExpectComplete(fanned, 25, 3, 3);
  ExpectComplete(alone, 25, 3, 3);
  EXPECT_EQ(VoyageHours(fanned), VoyageHours(alone));
  EXPECT_EQ(CsvRows(dir + "/fan/results.csv"), 25u * 3 * 3);
  // Each server did part of the work, and together all of it.
  size_t complete = 0;
  for (ServerProcess* s : {&a, &b, &c}) {
    const std::string port = std::to_string(s->grpc_port());
    EXPECT_THAT(fan.err, HasSubstr(std::string(":").append(port).append(": ")))
        << "no departures from " << s->address();
    s->Stop();
    EXPECT_EQ(s->exit_code(), 0) << s->log();
    auto store = OpenStore(s->study_db_path());
    ASSERT_TRUE(store);
    auto solves = store->CountSolves(id);
    ASSERT_TRUE(solves.ok()) << solves.status();
    EXPECT_GT(*solves, 0) << s->address() << " solved nothing";
    auto done = store->CompleteDepartures(id, 3);
    ASSERT_TRUE(done.ok()) << done.status();
    complete += done->size();
  }
  EXPECT_GE(complete, 25u);
}

TEST(CliStudy, AServerKilledInTheMiddleLosesNothing) {
  const ScopedTempDir tmp;  // this test's folder
  const std::string dir = tmp.path();
  ServerProcess a, b, c;
  for (const ServerProcess* s : {&a, &b, &c}) {
    ASSERT_GT(s->grpc_port(), 0) << "wxroute-server did not start\n" << s->log();
  }
  // 49 departures (every 90 min) x 3 factors on a finer ladder: a few seconds of work.
  constexpr int kDepartures = 49;
  const std::string study = kStudy +
                            " --depart-to 2000-07-04T00:00Z --every 90m --factors 0.9,1,1.1 "
                            "--ladder 5,7.5,10";
  const std::string client_db = dir + "/client.db";
  CliProcess cli(study + Servers({&a, &b, &c}) + " --parallel 3 --store " + client_db);
  // The id is printed once the study is in the store.
  std::string id;
  for (auto deadline = std::chrono::steady_clock::now() + 60s;
       id.empty() && cli.Running() && std::chrono::steady_clock::now() < deadline;) {
    id = StudyIdFrom(cli.Stderr());
    if (id.empty()) std::this_thread::sleep_for(20ms);
  }
  if (id.empty()) id = StudyIdFrom(cli.Stderr());
  ASSERT_EQ(id.size(), 32u) << cli.Stderr();
  // Wait for some departures, among them at least one solved by the server to be killed (its
  // first request may still be building grids when the others have answered), then kill it.
  size_t stored = 0;
  {
    auto store = OpenStore(client_db);
    ASSERT_TRUE(store);
    auto victim = OpenStore(b.study_db_path());
    ASSERT_TRUE(victim);
    for (auto deadline = std::chrono::steady_clock::now() + 60s;
         cli.Running() && std::chrono::steady_clock::now() < deadline;
         std::this_thread::sleep_for(20ms)) {
      auto done = store->CompleteDepartures(id, 3);
      ASSERT_TRUE(done.ok()) << done.status();
      stored = done->size();
      auto own = victim->CountSolves(id);
      if (stored >= 6 && own.ok() && *own > 0) break;
    }
  }
  ASSERT_TRUE(cli.Running()) << "the study ended before a server could be killed (" << stored
                             << " departures stored):\n"
                             << cli.Stderr();
  ASSERT_GE(stored, 6u);
  ASSERT_LT(stored, size_t(kDepartures)) << "too fast to kill a server in the middle";
  b.Kill(SIGKILL);
  const CliRun r = cli.Wait(180s);
  ASSERT_EQ(r.exit_code, 0) << r.err;
  EXPECT_THAT(r.err, HasSubstr("departures solved per server: "));
  // Exactly every departure x factor once, three grids each: nothing lost, nothing twice.
  const auto samples = LoadSamples(client_db, id);
  ExpectComplete(samples, kDepartures, 3, 3);
  {
    auto store = OpenStore(client_db);
    ASSERT_TRUE(store);
    EXPECT_EQ(*store->CountSolves(id), kDepartures * 3 * 3);
    EXPECT_EQ(store->CompleteDepartures(id, 3)->size(), size_t(kDepartures));
    EXPECT_EQ(store->Get(id)->state, "done");
  }
  // The killed server had done part of the work (its store survives SIGKILL).
  {
    auto store = OpenStore(b.study_db_path());
    ASSERT_TRUE(store);
    EXPECT_GT(*store->CountSolves(id), 0);
  }
  // The same hours as one run in process.
  const CliRun local =
      WxrouteWithin(study + " --local --parallel 2 --quiet --store " + dir + "/local.db", 240s);
  ASSERT_EQ(local.exit_code, 0) << local.err;
  EXPECT_EQ(VoyageHours(samples), VoyageHours(LoadSamples(dir + "/local.db", id)));
}

TEST(CliStudy, ShardThenResumeThenShow) {
  const ScopedTempDir tmp;  // this test's folder
  const std::string dir = tmp.path();
  const std::string db = dir + "/s.db";
  // 6 departures (every 6 h); shard 0 of 2: departures 0, 2, 4.
  const std::string study =
      kStudy + " --depart-to 2000-07-02T06:00Z --every 6h --factors 0.9,1,1.1 --ladder 10,15,20";
  const CliRun shard =
      WxrouteWithin(study + " --local --shard 0/2 --store " + db + " --out " + dir + "/shard");
  ASSERT_EQ(shard.exit_code, 0) << shard.err;
  const std::string id = StudyIdFrom(shard.err);
  ASSERT_EQ(id.size(), 32u) << shard.err;
  EXPECT_THAT(shard.err, HasSubstr("6 departures x 3 factors x 3 grids; 3 departures to solve"));
  EXPECT_THAT(shard.out, HasSubstr("9 of 18 samples"));
  {
    auto store = OpenStore(db);
    ASSERT_TRUE(store);
    EXPECT_EQ(*store->CompleteDepartures(id, 3), (std::set<int32_t>{0, 2, 4}));
  }
  // resume solves only what is missing, in process as the study was run.
  const CliRun resume = WxrouteWithin("study resume " + id + " --store " + db);
  ASSERT_EQ(resume.exit_code, 0) << resume.err;
  EXPECT_THAT(resume.err, HasSubstr("study " + id +
                                    ": 6 departures x 3 factors x 3 grids; 3 "
                                    "departures to solve in process"));
  EXPECT_THAT(resume.err, HasSubstr("solved 27 new solves"));
  EXPECT_THAT(resume.out, HasSubstr("18 of 18 samples"));
  const auto samples = LoadSamples(db, id);
  ExpectComplete(samples, 6, 3, 3);
  {
    auto store = OpenStore(db);
    ASSERT_TRUE(store);
    EXPECT_EQ(store->CompleteDepartures(id, 3)->size(), 6u);
    EXPECT_EQ(*store->CountSolves(id), 54);
  }
  // The files went to the study's folder (the first run's --out).
  EXPECT_EQ(CsvRows(dir + "/shard/results.csv"), 54u);
  // Nothing more to do.
  const CliRun again = WxrouteWithin("study resume " + id + " --local --store " + db);
  ASSERT_EQ(again.exit_code, 0) << again.err;
  EXPECT_THAT(again.err, HasSubstr("0 departures to solve"));
  EXPECT_EQ(LoadSamples(db, id).size(), 18u);
  // show: the statistics and the files, no solving.
  const CliRun show =
      WxrouteWithin("study show " + id + " --store " + db + " --out " + dir + "/show");
  ASSERT_EQ(show.exit_code, 0) << show.err;
  EXPECT_THAT(show.out, HasSubstr("study " + id + ": 18 of 18 samples (0 failed)"));
  EXPECT_THAT(show.out, HasSubstr("GCI at P = 1.00 over 6 departures"));
  EXPECT_THAT(show.out, HasSubstr("wrote 14 files to " + dir + "/show"));
  EXPECT_EQ(CsvRows(dir + "/show/results.csv"), 54u);
  EXPECT_EQ(CsvRows(dir + "/show/departures.csv"), 6u);
  EXPECT_THAT(ReadFile(dir + "/show/vt_vs_factor.svg"), HasSubstr("<svg"));
  EXPECT_EQ(ReadFile(dir + "/show/results.csv"), ReadFile(dir + "/shard/results.csv"));
}

TEST(CliStudy, BadInputExitsWithTwoBeforeAnyWork) {
  const ScopedTempDir tmp;  // this test's folder
  const std::string dir = tmp.path();
  struct Case {
    std::string args, message;
  };
  const std::string base = kStudy + " --local";
  const Case cases[] = {
      {base + " --depart-to 2000-06-30T00:00Z --every 6h --factors 0.9,1,1.1", "has no departures"},
      {base + " --depart-to 2000-07-01T18:00Z --every 6h --factors 0,1",
       "performance factor 0 is not allowed"},
      {base + " --depart-to 2000-07-01T18:00Z --every 6h --factors 1,-0.5",
       "factors must be numbers > 0"},
      {base + " --depart-to 2000-07-01T18:00Z --every 6h --factors 1 --ladder 10,8,20",
       "strictly increasing"},
      {base + " --depart-to 2000-07-01T18:00Z --every 6h --factors 1 --ladder 10,10.5,20",
       "below the allowed minimum of 1.1"},
      {base + " --depart-to 2000-07-01T18:00Z --every 6h --factors 1 --ladder 10,20",
       "needs 3 to 10"},
      {base + " --depart-to 2000-07-01T18:00Z --factors 1 --every 0h", "must be at least 1 minute"},
      {base + " --depart-to 2000-07-01T18:00Z --every 6h --factors 1 --shard 2/2", "--shard '2/2'"},
      {kStudy + " --local --factors 1", "--depart-to is required"},
      {base + " --depart-to 2000-07-01T18:00Z --factors 1 --estimator gci4", "gci3"},
      {base + " --depart-to 2000-07-01T18:00Z --factors 1 --arcs curvy", "use hull or paper"},
  };
  int i = 0;
  for (const Case& c : cases) {
    const std::string db = dir + "/bad" + std::to_string(++i) + ".db";
    const std::string out = dir + "/out" + std::to_string(i);
    const CliRun r = WxrouteWithin(c.args + " --store " + db + " --out " + out, 60s);
    EXPECT_EQ(r.exit_code, 2) << c.args << "\n" << r.err;
    EXPECT_THAT(r.err, HasSubstr(c.message)) << c.args;
    EXPECT_THAT(r.err, testing::Not(HasSubstr("solves/s"))) << c.args;  // no work started
    EXPECT_FALSE(std::filesystem::exists(out)) << c.args;
    if (std::filesystem::exists(db)) {
      auto store = OpenStore(db);
      ASSERT_TRUE(store);
      EXPECT_TRUE(store->List()->empty()) << c.args;
    }
  }
  // An unknown study id.
  const std::string unknown = "0123456789abcdef0123456789abcdef";
  for (const std::string cmd : {"resume", "show"}) {
    const CliRun r = WxrouteWithin("study " + cmd + " " + unknown + " --store " + dir +
                                       "/unknown.db" + (cmd == "resume" ? " --local" : ""),
                                   60s);
    EXPECT_NE(r.exit_code, 0) << cmd;
    EXPECT_NE(r.exit_code, CliRun::kTimedOut) << cmd;
    EXPECT_THAT(r.err, HasSubstr("there is no study with id " + unknown)) << cmd;
  }
}

TEST(CliStudy, NoServerThereFailsNamingIt) {
  const ScopedTempDir tmp;  // this test's folder
  const std::string dir = tmp.path();
  const CliRun r = WxrouteWithin(
      kSmall + " --server 127.0.0.1:1 --retries 1 --store " + dir + "/s.db --out " + dir + "/out",
      90s);
  EXPECT_NE(r.exit_code, 0) << r.err;
  EXPECT_NE(r.exit_code, CliRun::kTimedOut) << "the CLI hung on a server that is not there";
  EXPECT_THAT(r.err, HasSubstr("no server at 127.0.0.1:1 answers"));
  EXPECT_THAT(r.err, HasSubstr("wxroute study resume "));
  EXPECT_THAT(r.err, HasSubstr(" --store " + dir + "/s.db"));  // the hint names this store
  EXPECT_THAT(r.err, testing::Not(HasSubstr("departures solved per server")));  // by none
  EXPECT_THAT(r.out, testing::Not(HasSubstr("nan")));  // no statistics of nothing
  // The study is stored (nothing solved), to resume later.
  const std::string id = StudyIdFrom(r.err);
  ASSERT_EQ(id.size(), 32u) << r.err;
  auto store = OpenStore(dir + "/s.db");
  ASSERT_TRUE(store);
  EXPECT_EQ(*store->CountSolves(id), 0);
  EXPECT_EQ(store->Get(id)->state, "partial");
}

// Several processes (here: connections) opening one new store at once all get it: those that
// do not create the schema find it created (the CLI and a reader of its --store, two shards).
TEST(CliStudy, TwoOpeningANewStoreAtOnceBothSucceed) {
  const ScopedTempDir tmp;  // this test's folder
  const std::string dir = tmp.path();
  for (int round = 0; round < 20; ++round) {
    const std::string path = dir + "/race" + std::to_string(round) + ".db";
    std::vector<std::thread> threads;
    std::vector<std::string> errors(4);
    for (int t = 0; t < 4; ++t) {
      threads.emplace_back([&, t] {
        auto store = StudyStore::Open(path);
        if (!store.ok()) errors[t] = store.status().ToString();
      });
    }
    for (auto& t : threads) t.join();
    for (const std::string& e : errors) EXPECT_EQ(e, "") << "round " << round;
  }
}

// The paper's method: its lattice, arcs and three grids by default, Celik's GCI for the bars, and
// the id a paper study had before these options existed (the same as naming them all).
TEST(CliStudy, PaperModeAndEstimatorOption) {
  const ScopedTempDir tmp;
  const std::string dir = tmp.path();
  const std::string one = kStudy + " --depart-to 2000-07-01T00:00Z --factors 1 --local";
  const CliRun paper = WxrouteWithin(one + " --lattice paper --store " + dir + "/p.db");
  ASSERT_EQ(paper.exit_code, 0) << paper.err;
  EXPECT_THAT(paper.err, HasSubstr("1 departures x 1 factors x 3 grids"));
  EXPECT_THAT(paper.out, HasSubstr("paper lattice, paper arcs, 3 grids (10,15,20 nm), error bars: "
                                   "Celik's three-grid GCI"));
  EXPECT_THAT(paper.out, HasSubstr("trusted (monotone with 0.5 <= p <= 4)"));
  const CliRun named = WxrouteWithin(one +
                                     " --lattice paper --arcs paper --estimator gci3 --ladder "
                                     "10,15,20 --store " +
                                     dir + "/p.db");
  ASSERT_EQ(named.exit_code, 0) << named.err;
  EXPECT_EQ(StudyIdFrom(named.err), StudyIdFrom(paper.err));
  EXPECT_THAT(named.err, HasSubstr("0 departures to solve"));  // the same study, stored
  // Celik's GCI asked for on the default five grids: another study, bars from the GCI.
  const CliRun gci = WxrouteWithin(one + " --estimator gci3 --store " + dir + "/g.db");
  ASSERT_EQ(gci.exit_code, 0) << gci.err;
  EXPECT_THAT(gci.out, HasSubstr("5 grids (10,12.5,15,17.5,20 nm), error bars: Celik's"));
  const CliRun lsq = WxrouteWithin(one + " --store " + dir + "/l.db");
  ASSERT_EQ(lsq.exit_code, 0) << lsq.err;
  EXPECT_NE(StudyIdFrom(gci.err), StudyIdFrom(lsq.err));
  EXPECT_THAT(lsq.out, HasSubstr("error bars: least squares"));
}

// Adaptive refinement from the CLI: each sample is refined below the ladder until the target or
// the arc budget, and the summary says where and why it stopped.
TEST(CliStudy, AdaptiveRefinementReportsWhereAndWhyItStopped) {
  const ScopedTempDir tmp;  // this test's folder
  const std::string dir = tmp.path();
  // A target no grid meets and a budget that stops the refinement after a few steps.
  const CliRun r = WxrouteWithin(kStudy +
                                     " --depart-to 2000-07-01T00:00Z --factors 1 --local "
                                     "--adaptive-gci 0.00001 --adaptive-max-arcs 3000000 --out " +
                                     dir + "/out --store " + dir + "/s.db",
                                 std::chrono::seconds(240));
  ASSERT_EQ(r.exit_code, 0) << r.err;
  EXPECT_THAT(r.out,
              HasSubstr("adaptive refinement to U/V < 0.001 % (least_squares): 1 arc_budget"));
  const std::string csv = ReadFile(dir + "/out/results.csv");
  EXPECT_THAT(csv, HasSubstr(",arc_budget,"));
  // The ladder (5 grids) and at least one refinement at 0.75 d_n = 7.5 nm.
  EXPECT_GE(CsvRows(dir + "/out/results.csv"), 6u);
  EXPECT_THAT(csv, HasSubstr(",7.500,"));
}

}  // namespace
