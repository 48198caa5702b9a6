#include <gmock/gmock.h>
#include <gtest/gtest.h>
#include <netinet/in.h>
#include <signal.h>
#include <sqlite3.h>
#include <sys/socket.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <limits>
#include <map>
#include <mutex>
#include <set>
#include <string>
#include <system_error>
#include <thread>
#include <vector>

#include "server/run_log.h"
#include "server/text_bytes.h"
#include "store/store_url.h"
#include "tests/pg_fixture.h"
#include "tests/temp_dir.h"

namespace wxroute::server {
namespace {

namespace fs = std::filesystem;
using ::testing::HasSubstr;
using ::testing::Not;

constexpr const char* kDbFileSuffixes[] = {"", "-wal", "-shm", "-journal"};

// A database path unique to the running test (and suffix), in the test process's own temporary
// directory (removed at exit).
std::string TempDbPath(const std::string& suffix = "") {
  const testing::TestInfo* info = testing::UnitTest::GetInstance()->current_test_info();
  std::string name =
      std::string("runlog_") + info->test_suite_name() + "_" + info->name() + suffix + ".db";
  std::replace(name.begin(), name.end(), '/', '_');
  const std::string path = testing_support::ProcessTempDir().File(name);
  for (const char* extra : kDbFileSuffixes) fs::remove(path + extra);
  return path;
}

std::unique_ptr<RunLog> OpenOrDie(const std::string& path) {
  StatusOr<std::unique_ptr<RunLog>> log = RunLog::Open(path);
  EXPECT_TRUE(log.ok()) << log.status();
  return log.ok() ? *std::move(log) : nullptr;
}

// Runs raw SQL on a database file through the C API (for hand-made fixtures).
void ExecRaw(const std::string& path, const std::string& sql) {
  sqlite3* db = nullptr;
  ASSERT_EQ(sqlite3_open(path.c_str(), &db), SQLITE_OK);
  char* error = nullptr;
  const int rc = sqlite3_exec(db, sql.c_str(), nullptr, nullptr, &error);
  EXPECT_EQ(rc, SQLITE_OK) << (error != nullptr ? error : "") << "\n" << sql;
  sqlite3_free(error);
  sqlite3_close(db);
}

// The first column of the first row of a query, as text.
std::string QueryRaw(const std::string& path, const std::string& sql) {
  sqlite3* db = nullptr;
  EXPECT_EQ(sqlite3_open(path.c_str(), &db), SQLITE_OK);
  sqlite3_stmt* stmt = nullptr;
  std::string result;
  EXPECT_EQ(sqlite3_prepare_v2(db, sql.c_str(), -1, &stmt, nullptr), SQLITE_OK) << sql;
  if (sqlite3_step(stmt) == SQLITE_ROW && sqlite3_column_text(stmt, 0) != nullptr) {
    result = reinterpret_cast<const char*>(sqlite3_column_text(stmt, 0));
  }
  sqlite3_finalize(stmt);
  sqlite3_close(db);
  return result;
}

RunRecord FullRecord(int i) {
  RunRecord r;
  r.method = "SolveRoute";
  r.transport = "grpc";
  r.received_unix_ms = 1'700'000'000'000 + i;
  r.started_unix_ms = r.received_unix_ms + 3;
  r.finished_unix_ms = r.received_unix_ms + 250;
  r.peer = "ipv4:127.0.0.1:53522";
  r.request_json = R"({"start":{"lat":50.1,"lon":-1.2},"finish":{"lat":43.3,"lon":-9.0}})";
  r.status_code = "OK";
  r.status_message = "";
  r.route_key = MakeRouteKey(50.1, -1.2, 43.3, -9.0);
  r.voyage_hours = 71.25 + i;
  r.gci_fine = 0.0123;
  r.half_width_hours = 0.5;
  r.convergence = "monotone";
  r.grids = 3;
  r.arcs = 12'345'678'901;
  r.solve_ms = 181.5;
  r.dataset_id = "gfs-2024-01-01";
  r.dataset_sha256 = std::string(64, 'a') + "," + std::string(64, 'b');
  r.polar_id = "first40";
  r.polar_sha256 = std::string(64, 'c');
  r.server_version = "0.1.0";
  r.lattice = i % 2 == 0 ? "converging" : "paper";
  r.arc_model = i % 2 == 0 ? "hull" : "paper";
  r.estimator = i % 3 == 0 ? std::nullopt : std::optional<std::string>("least_squares");
  r.ladder_grids = i % 5 == 0 ? std::nullopt : std::optional<int64_t>(5);
  r.arc_weather = i % 2 == 0 ? "trapezoid" : "start";
  r.dataset_version = i % 4 == 0 ? std::nullopt : std::optional<std::string>("gfs-2024010100");
  return r;
}

// Every run in the log, newest first, through List with the given filters and page size.
std::vector<RunRecord> ListAll(const RunLog& log, RunQuery query, int* pages = nullptr) {
  std::vector<RunRecord> all;
  int count = 0;
  for (;;) {
    StatusOr<RunPage> page = log.List(query);
    EXPECT_TRUE(page.ok()) << page.status();
    if (!page.ok()) break;
    ++count;
    all.insert(all.end(), page->runs.begin(), page->runs.end());
    if (page->next_page_token.empty()) break;
    query.page_token = page->next_page_token;
    if (count > 100000) break;
  }
  if (pages != nullptr) *pages = count;
  return all;
}

std::vector<std::string> Ids(const std::vector<RunRecord>& runs) {
  std::vector<std::string> ids;
  for (const RunRecord& r : runs) ids.push_back(r.id);
  return ids;
}

// Newest first: received descending, then id descending.
void SortNewestFirst(std::vector<RunRecord>* runs) {
  std::sort(runs->begin(), runs->end(), [](const RunRecord& a, const RunRecord& b) {
    if (a.received_unix_ms != b.received_unix_ms) return a.received_unix_ms > b.received_unix_ms;
    return a.id > b.id;
  });
}

bool IsLowerHex32(const std::string& id) {
  return id.size() == 32 && std::all_of(id.begin(), id.end(), [](char c) {
           return (c >= '0' && c <= '9') || (c >= 'a' && c <= 'f');
         });
}

// The behaviour tests run on both backends: a SQLite file, and a fresh database of a real
// PostgreSQL server (tests/pg_fixture.h; skipped, saying why, when PostgreSQL is not installed).
class RunLogBackendTest : public testing_support::StoreBackendTest {
 protected:
  // A new, empty store: a file path, or a PostgreSQL URL (password included) of a new database.
  std::string NewStore() {
    if (sqlite()) return TempDbPath();
    return pg_->UrlWithPassword(NewDatabase());
  }
};

INSTANTIATE_TEST_SUITE_P(Backends, RunLogBackendTest, testing::Values("sqlite", "postgresql"),
                         RunLogBackendTest::Name);

TEST_P(RunLogBackendTest, RoundTripsEveryField) {
  auto log = OpenOrDie(NewStore());
  ASSERT_NE(log, nullptr);
  EXPECT_EQ(log->schema_version(), 6);

  RunRecord full = FullRecord(7);
  StatusOr<std::string> id = log->Insert(full);
  ASSERT_TRUE(id.ok()) << id.status();
  EXPECT_TRUE(IsLowerHex32(*id)) << *id;
  full.id = *id;
  full.request_json_bytes = static_cast<int64_t>(full.request_json.size());
  full.request_sha256 = Sha256Hex(full.request_json);
  StatusOr<RunRecord> got = log->Get(*id);
  ASSERT_TRUE(got.ok()) << got.status();
  EXPECT_EQ(*got, full);

  // A rejection: never started, no route, every optional null, a caller-chosen id.
  RunRecord rejected;
  rejected.id = "caller-chosen-id";
  rejected.method = "GET /v1/runs";
  rejected.transport = "http";
  rejected.received_unix_ms = 1'700'000'000'000;
  rejected.peer = "ipv6:[::1]:40000";
  rejected.request_json = "{}";
  rejected.status_code = "RESOURCE_EXHAUSTED";
  rejected.status_message = "queue full (64 waiting)";
  rejected.solve_ms = 0;
  ASSERT_EQ(*log->Insert(rejected), "caller-chosen-id");
  rejected.request_json_bytes = 2;
  rejected.request_sha256 = Sha256Hex("{}");
  got = log->Get("caller-chosen-id");
  ASSERT_TRUE(got.ok()) << got.status();
  EXPECT_EQ(*got, rejected);
  EXPECT_FALSE(got->voyage_hours.has_value());
  EXPECT_FALSE(got->gci_fine.has_value());
  EXPECT_FALSE(got->half_width_hours.has_value());
  EXPECT_EQ(got->started_unix_ms, 0);

  // Extreme doubles survive bit for bit; NaN (SQLite has none) becomes null.
  RunRecord extreme = FullRecord(1);
  extreme.voyage_hours = std::numeric_limits<double>::denorm_min();
  extreme.gci_fine = -0.1;
  extreme.half_width_hours = std::numeric_limits<double>::quiet_NaN();
  extreme.solve_ms = std::numeric_limits<double>::infinity();
  id = log->Insert(extreme);
  ASSERT_TRUE(id.ok()) << id.status();
  got = log->Get(*id);
  ASSERT_TRUE(got.ok());
  EXPECT_EQ(got->voyage_hours, std::numeric_limits<double>::denorm_min());
  EXPECT_EQ(got->gci_fine, -0.1);
  EXPECT_FALSE(got->half_width_hours.has_value());
  EXPECT_EQ(got->solve_ms, std::numeric_limits<double>::infinity());

  EXPECT_EQ(*log->Count(), 3);
}

TEST_P(RunLogBackendTest, IdsAreUniqueAndDuplicatesRefused) {
  auto log = OpenOrDie(NewStore());
  ASSERT_NE(log, nullptr);
  std::set<std::string> ids;
  for (int i = 0; i < 500; ++i) {
    StatusOr<std::string> id = log->Insert(FullRecord(i));
    ASSERT_TRUE(id.ok()) << id.status();
    EXPECT_TRUE(IsLowerHex32(*id)) << *id;
    ids.insert(*id);
  }
  EXPECT_EQ(ids.size(), 500u);

  RunRecord again = FullRecord(0);
  again.id = *ids.begin();
  StatusOr<std::string> duplicate = log->Insert(again);
  EXPECT_EQ(duplicate.status().code(), absl::StatusCode::kAlreadyExists) << duplicate.status();
  EXPECT_THAT(duplicate.status().message(), HasSubstr(again.id));
  EXPECT_THAT(duplicate.status().message(),
              HasSubstr(sqlite() ? "UNIQUE constraint failed" : "the id is taken"));

  RunRecord long_id = FullRecord(0);
  long_id.id = std::string(129, 'x');
  EXPECT_EQ(log->Insert(long_id).status().code(), absl::StatusCode::kInvalidArgument);
  RunRecord nan_solve = FullRecord(0);
  nan_solve.solve_ms = std::nan("");
  EXPECT_EQ(log->Insert(nan_solve).status().code(), absl::StatusCode::kInvalidArgument);

  StatusOr<RunRecord> missing = log->Get("0123456789abcdef0123456789abcdef");
  EXPECT_EQ(missing.status().code(), absl::StatusCode::kNotFound);
  EXPECT_THAT(missing.status().message(), HasSubstr("0123456789abcdef0123456789abcdef"));
  EXPECT_EQ(*log->Count(), 500);
}

// 40 runs over 20 distinct times (two per millisecond, so the id tie-break matters), 3 routes,
// 3 status codes and 2 methods.
std::vector<RunRecord> InsertMix(RunLog& log) {
  const std::vector<std::string> routes = {MakeRouteKey(50, -1, 43, -9), MakeRouteKey(1, 2, 3, 4),
                                           ""};
  const std::vector<std::string> codes = {"OK", "INVALID_ARGUMENT", "DEADLINE_EXCEEDED"};
  std::vector<RunRecord> all;
  for (int i = 0; i < 40; ++i) {
    RunRecord r = FullRecord(i);
    // Inserted out of time order on purpose.
    r.received_unix_ms = 1'000'000 + 1000 * ((i * 7) % 20);
    r.route_key = routes[static_cast<size_t>(i) % routes.size()];
    r.status_code = codes[static_cast<size_t>(i / 2) % codes.size()];
    r.method = i % 4 == 0 ? "PutPolar" : "SolveRoute";
    StatusOr<std::string> id = log.Insert(r);
    EXPECT_TRUE(id.ok()) << id.status();
    r.id = *id;
    r.request_json_bytes = static_cast<int64_t>(r.request_json.size());
    r.request_sha256 = Sha256Hex(r.request_json);
    all.push_back(r);
  }
  SortNewestFirst(&all);
  return all;
}

template <typename Pred>
std::vector<RunRecord> Filter(const std::vector<RunRecord>& all, Pred pred) {
  std::vector<RunRecord> out;
  std::copy_if(all.begin(), all.end(), std::back_inserter(out), pred);
  return out;
}

TEST_P(RunLogBackendTest, ListsNewestFirstWithFilters) {
  auto log = OpenOrDie(NewStore());
  ASSERT_NE(log, nullptr);
  const std::vector<RunRecord> all = InsertMix(*log);

  RunQuery everything;
  everything.page_size = 1000;
  StatusOr<RunPage> page = log->List(everything);
  ASSERT_TRUE(page.ok()) << page.status();
  EXPECT_EQ(page->runs, all);
  EXPECT_TRUE(page->next_page_token.empty());

  RunQuery range = everything;  // inclusive on both ends
  range.received_from_unix_ms = 1'005'000;
  range.received_to_unix_ms = 1'009'000;
  EXPECT_EQ(log->List(range)->runs, Filter(all, [](const RunRecord& r) {
              return r.received_unix_ms >= 1'005'000 && r.received_unix_ms <= 1'009'000;
            }));
  EXPECT_EQ(log->List(range)->runs.size(), 10u);  // 5 times x 2 runs

  RunQuery from_only = everything;
  from_only.received_from_unix_ms = 1'018'000;
  EXPECT_EQ(Ids(log->List(from_only)->runs),
            Ids(Filter(all, [](const RunRecord& r) { return r.received_unix_ms >= 1'018'000; })));

  RunQuery route = everything;
  route.route_key = MakeRouteKey(1, 2, 3, 4);
  const auto by_route =
      Filter(all, [&](const RunRecord& r) { return r.route_key == *route.route_key; });
  EXPECT_EQ(Ids(log->List(route)->runs), Ids(by_route));
  EXPECT_FALSE(by_route.empty());

  RunQuery status = everything;
  status.status_code = "DEADLINE_EXCEEDED";
  const auto by_status =
      Filter(all, [](const RunRecord& r) { return r.status_code == "DEADLINE_EXCEEDED"; });
  EXPECT_EQ(Ids(log->List(status)->runs), Ids(by_status));
  EXPECT_FALSE(by_status.empty());

  RunQuery method = everything;
  method.method = "PutPolar";
  EXPECT_EQ(Ids(log->List(method)->runs),
            Ids(Filter(all, [](const RunRecord& r) { return r.method == "PutPolar"; })));
  EXPECT_EQ(log->List(method)->runs.size(), 10u);

  RunQuery combined = range;
  combined.status_code = "OK";
  combined.method = "SolveRoute";
  combined.route_key = MakeRouteKey(50, -1, 43, -9);
  EXPECT_EQ(Ids(log->List(combined)->runs), Ids(Filter(all, [&](const RunRecord& r) {
              return r.received_unix_ms >= 1'005'000 && r.received_unix_ms <= 1'009'000 &&
                     r.status_code == "OK" && r.method == "SolveRoute" &&
                     r.route_key == *combined.route_key;
            })));

  RunQuery none = everything;
  none.status_code = "NOT_FOUND";
  page = log->List(none);
  ASSERT_TRUE(page.ok());
  EXPECT_TRUE(page->runs.empty());
  EXPECT_TRUE(page->next_page_token.empty());
}

TEST_P(RunLogBackendTest, PagesWithoutDuplicatesOrGaps) {
  auto log = OpenOrDie(NewStore());
  ASSERT_NE(log, nullptr);
  const std::vector<RunRecord> all = InsertMix(*log);

  // 40 runs in pages of 15: 15 + 15 + 10, the last without a token.
  RunQuery query;
  query.page_size = 15;
  StatusOr<RunPage> p1 = log->List(query);
  ASSERT_TRUE(p1.ok()) << p1.status();
  ASSERT_EQ(p1->runs.size(), 15u);
  ASSERT_FALSE(p1->next_page_token.empty());

  // A run inserted between pages is newer than everything: later pages do not shift.
  RunRecord newest = FullRecord(99);
  newest.received_unix_ms = 2'000'000;
  ASSERT_TRUE(log->Insert(newest).ok());

  query.page_token = p1->next_page_token;
  StatusOr<RunPage> p2 = log->List(query);
  ASSERT_TRUE(p2.ok()) << p2.status();
  ASSERT_EQ(p2->runs.size(), 15u);
  query.page_token = p2->next_page_token;
  StatusOr<RunPage> p3 = log->List(query);
  ASSERT_TRUE(p3.ok()) << p3.status();
  ASSERT_EQ(p3->runs.size(), 10u);
  EXPECT_TRUE(p3->next_page_token.empty());

  std::vector<RunRecord> joined = p1->runs;
  joined.insert(joined.end(), p2->runs.begin(), p2->runs.end());
  joined.insert(joined.end(), p3->runs.begin(), p3->runs.end());
  EXPECT_EQ(joined, all);

  // An exact multiple: the page that fills the log has no token.
  RunQuery exact;
  exact.page_size = 41;
  StatusOr<RunPage> whole = log->List(exact);
  ASSERT_TRUE(whole.ok());
  EXPECT_EQ(whole->runs.size(), 41u);
  EXPECT_TRUE(whole->next_page_token.empty());

  // Filtered paging, page size 1 (every boundary falls between two runs of the same time).
  RunQuery ok_only;
  ok_only.status_code = "OK";
  ok_only.page_size = 1;
  int pages = 0;
  const auto listed = ListAll(*log, ok_only, &pages);
  std::vector<RunRecord> expected_ok =
      Filter(all, [](const RunRecord& r) { return r.status_code == "OK"; });
  RunRecord newest_stored = *log->Get(log->List(RunQuery{})->runs.front().id);
  expected_ok.insert(expected_ok.begin(), newest_stored);
  EXPECT_EQ(Ids(listed), Ids(expected_ok));
  EXPECT_EQ(pages, static_cast<int>(expected_ok.size()));
  const std::vector<std::string> ids = Ids(listed);
  EXPECT_EQ(std::set<std::string>(ids.begin(), ids.end()).size(), ids.size());
}

TEST_P(RunLogBackendTest, BadQueriesAreInvalidArgument) {
  auto log = OpenOrDie(NewStore());
  ASSERT_NE(log, nullptr);
  InsertMix(*log);

  for (int size : {0, -1, 1001, std::numeric_limits<int>::max()}) {
    RunQuery q;
    q.page_size = size;
    StatusOr<RunPage> page = log->List(q);
    EXPECT_EQ(page.status().code(), absl::StatusCode::kInvalidArgument) << size;
    EXPECT_THAT(page.status().message(), HasSubstr("page_size"));
    EXPECT_THAT(page.status().message(), HasSubstr("between 1 and 1000"));
  }
  for (int size : {1, 1000}) {
    RunQuery q;
    q.page_size = size;
    EXPECT_TRUE(log->List(q).ok()) << size;
  }

  RunQuery first;
  first.page_size = 5;
  const std::string good = log->List(first)->next_page_token;
  ASSERT_FALSE(good.empty());
  for (const std::string& token :
       {std::string("garbage"), std::string("!!!!"), std::string("cjEuMDAwMDAwMDAwMDAwMDAwMC4x"),
        good.substr(0, good.size() / 2), good + "x", "x" + good, std::string(5000, 'A'),
        std::string("'); DROP TABLE runs; --"), std::string("\0\0", 2)}) {
    RunQuery q = first;
    q.page_token = token;
    StatusOr<RunPage> page = log->List(q);
    EXPECT_EQ(page.status().code(), absl::StatusCode::kInvalidArgument) << token;
    EXPECT_THAT(page.status().message(), HasSubstr("page_token"));
  }

  // A token is bound to the filters it was issued for; the page size may change.
  RunQuery other_filters = first;
  other_filters.page_token = good;
  other_filters.status_code = "OK";
  StatusOr<RunPage> mismatched = log->List(other_filters);
  EXPECT_EQ(mismatched.status().code(), absl::StatusCode::kInvalidArgument);
  EXPECT_THAT(mismatched.status().message(), HasSubstr("other filters"));
  RunQuery bigger_page = first;
  bigger_page.page_token = good;
  bigger_page.page_size = 100;
  EXPECT_EQ(log->List(bigger_page)->runs.size(), 35u);

  RunQuery reversed;
  reversed.received_from_unix_ms = 10;
  reversed.received_to_unix_ms = 9;
  EXPECT_EQ(log->List(reversed).status().code(), absl::StatusCode::kInvalidArgument);
  EXPECT_EQ(*log->Count(), 40);
}

TEST_P(RunLogBackendTest, ReopeningKeepsEveryRow) {
  const std::string path = NewStore();
  std::vector<RunRecord> written;
  {
    auto log = OpenOrDie(path);
    ASSERT_NE(log, nullptr);
    for (int i = 0; i < 100; ++i) {
      RunRecord r = FullRecord(i);
      r.id = *log->Insert(r);
      r.request_json_bytes = static_cast<int64_t>(r.request_json.size());
      r.request_sha256 = Sha256Hex(r.request_json);
      written.push_back(r);
    }
  }
  for (int round = 0; round < 2; ++round) {
    auto log = OpenOrDie(path);
    ASSERT_NE(log, nullptr);
    EXPECT_EQ(log->schema_version(), 6);
    EXPECT_EQ(*log->Count(), 100);
    for (const RunRecord& r : written) {
      StatusOr<RunRecord> got = log->Get(r.id);
      ASSERT_TRUE(got.ok()) << got.status();
      EXPECT_EQ(*got, r);
    }
  }
  if (sqlite()) {
    EXPECT_EQ(QueryRaw(path, "PRAGMA journal_mode"), "wal");
    EXPECT_EQ(QueryRaw(path, "PRAGMA user_version"), "6");
  } else {
    EXPECT_EQ(pg_->Query(database_,
                         "SELECT version FROM schema_version WHERE component = "
                         "'run_log'"),
              "6");
  }
}

TEST_P(RunLogBackendTest, TwoHandlesOnOneFileSeeEachOther) {
  const std::string path = NewStore();
  auto a = OpenOrDie(path);
  auto b = OpenOrDie(path);
  ASSERT_NE(a, nullptr);
  ASSERT_NE(b, nullptr);
  const std::string id = *a->Insert(FullRecord(1));
  EXPECT_TRUE(b->Get(id).ok());
  EXPECT_TRUE(b->Insert(FullRecord(2)).ok());
  EXPECT_EQ(*a->Count(), 2);
}

// The version-1 format as released: no transport, half_width_hours or truncation columns, and
// only the received-time index.
constexpr const char* kV1Schema = R"sql(
CREATE TABLE runs (
  id TEXT PRIMARY KEY NOT NULL, method TEXT NOT NULL, received_unix_ms INTEGER NOT NULL,
  started_unix_ms INTEGER NOT NULL, finished_unix_ms INTEGER NOT NULL, peer TEXT NOT NULL,
  request_json TEXT NOT NULL, status_code TEXT NOT NULL, status_message TEXT NOT NULL,
  route_key TEXT NOT NULL, voyage_hours REAL, gci_fine REAL, convergence TEXT NOT NULL,
  grids INTEGER NOT NULL, arcs INTEGER NOT NULL, solve_ms REAL NOT NULL,
  dataset_id TEXT NOT NULL, dataset_sha256 TEXT NOT NULL, polar_id TEXT NOT NULL,
  polar_sha256 TEXT NOT NULL, server_version TEXT NOT NULL);
CREATE INDEX runs_by_received ON runs (received_unix_ms DESC, id DESC);
PRAGMA user_version = 1;
)sql";

TEST(RunLogTest, MigratesVersion1Forward) {
  const std::string path = TempDbPath();
  ExecRaw(path, kV1Schema);
  ExecRaw(path, R"sql(
INSERT INTO runs VALUES ('00000000000000000000000000000001', 'SolveRoute', 1600000000000,
  1600000000005, 1600000000900, 'ipv4:10.0.0.1:1234', '{"start":"café"}', 'OK', '',
  '50.000,-1.000>43.000,-9.000', 70.5, 0.01, 'monotone', 3, 1000000, 12.5, 'gfs', 'aa,bb',
  'first40', 'cc', '0.0.9');
)sql");
  ASSERT_EQ(QueryRaw(path, "PRAGMA user_version"), "1");

  auto log = OpenOrDie(path);
  ASSERT_NE(log, nullptr);
  EXPECT_EQ(log->schema_version(), 6);
  StatusOr<RunRecord> got = log->Get("00000000000000000000000000000001");
  ASSERT_TRUE(got.ok()) << got.status();
  RunRecord expected;
  expected.id = "00000000000000000000000000000001";
  expected.method = "SolveRoute";
  expected.transport = "grpc";  // version 1 only spoke gRPC
  expected.received_unix_ms = 1600000000000;
  expected.started_unix_ms = 1600000000005;
  expected.finished_unix_ms = 1600000000900;
  expected.peer = "ipv4:10.0.0.1:1234";
  expected.request_json = "{\"start\":\"caf\xc3\xa9\"}";
  expected.request_json_bytes = 17;  // bytes, not characters
  expected.status_code = "OK";
  expected.route_key = "50.000,-1.000>43.000,-9.000";
  expected.voyage_hours = 70.5;
  expected.gci_fine = 0.01;
  expected.convergence = "monotone";
  expected.grids = 3;
  expected.arcs = 1000000;
  expected.solve_ms = 12.5;
  expected.dataset_id = "gfs";
  expected.dataset_sha256 = "aa,bb";
  expected.polar_id = "first40";
  expected.polar_sha256 = "cc";
  expected.server_version = "0.0.9";
  EXPECT_EQ(*got, expected);

  // The migrated file works like a fresh one: new rows, filtered lists, the v2 indexes.
  RunRecord fresh = FullRecord(1);
  fresh.status_code = "INTERNAL";
  ASSERT_TRUE(log->Insert(fresh).ok());
  RunQuery by_status;
  by_status.status_code = "OK";
  EXPECT_EQ(Ids(log->List(by_status)->runs), std::vector<std::string>{expected.id});
  log.reset();
  EXPECT_EQ(QueryRaw(path, "PRAGMA user_version"), "6");
  for (const char* index :
       {"runs_by_received", "runs_by_route", "runs_by_status", "runs_by_method"}) {
    EXPECT_EQ(QueryRaw(path, std::string("SELECT name FROM sqlite_schema WHERE type = 'index' AND "
                                         "name = '") +
                                 index + "'"),
              index);
  }
  // Same columns as a database created fresh at version 2.
  const std::string fresh_path = TempDbPath("_fresh");
  ASSERT_NE(OpenOrDie(fresh_path), nullptr);
  const char* columns =
      "SELECT group_concat(name || ':' || type || ':' || \"notnull\" || ':' || "
      "coalesce(dflt_value, ''), ',') FROM pragma_table_info('runs')";
  EXPECT_EQ(QueryRaw(path, columns), QueryRaw(fresh_path, columns));
}

// The version-3 format: version 1 plus the released steps to 2 and 3, before the discretisation
// columns.
constexpr const char* kV2AndV3Steps = R"sql(
ALTER TABLE runs ADD COLUMN transport TEXT NOT NULL DEFAULT '';
ALTER TABLE runs ADD COLUMN half_width_hours REAL;
ALTER TABLE runs ADD COLUMN request_json_truncated INTEGER NOT NULL DEFAULT 0;
ALTER TABLE runs ADD COLUMN request_json_bytes INTEGER NOT NULL DEFAULT 0;
UPDATE runs SET transport = 'grpc', request_json_bytes = length(CAST(request_json AS BLOB));
CREATE INDEX runs_by_route ON runs (route_key, received_unix_ms DESC, id DESC);
CREATE INDEX runs_by_status ON runs (status_code, received_unix_ms DESC, id DESC);
CREATE INDEX runs_by_method ON runs (method, received_unix_ms DESC, id DESC);
ALTER TABLE runs ADD COLUMN request_sha256 TEXT NOT NULL DEFAULT '';
PRAGMA user_version = 3;
)sql";

// Rows of a version-3 file keep every value and read the new columns as absent (NULL: their
// discretisation was not recorded); new rows store theirs.
TEST(RunLogTest, MigratesVersion3ForwardWithTheDiscretisationAbsent) {
  const std::string path = TempDbPath();
  ExecRaw(path, kV1Schema);
  ExecRaw(path, R"sql(
INSERT INTO runs VALUES ('00000000000000000000000000000003', 'SolveRoute', 1700000000000,
  1700000000005, 1700000000900, 'ipv4:127.0.0.1:1234', '{}', 'OK', '',
  '50.000,-1.000>43.000,-9.000', 70.5, 0.01, 'monotone', 5, 1000, 12.5, 'gfs', 'aa',
  'first40', 'cc', '0.1.0');
)sql");
  ExecRaw(path, kV2AndV3Steps);
  ASSERT_EQ(QueryRaw(path, "PRAGMA user_version"), "3");
  auto log = OpenOrDie(path);
  ASSERT_NE(log, nullptr);
  EXPECT_EQ(log->schema_version(), 6);
  StatusOr<RunRecord> old = log->Get("00000000000000000000000000000003");
  ASSERT_TRUE(old.ok()) << old.status();
  EXPECT_EQ(old->grids, 5);
  EXPECT_DOUBLE_EQ(old->voyage_hours.value_or(0), 70.5);
  EXPECT_FALSE(old->lattice.has_value());
  EXPECT_FALSE(old->arc_model.has_value());
  EXPECT_FALSE(old->estimator.has_value());
  EXPECT_FALSE(old->ladder_grids.has_value());
  EXPECT_FALSE(old->arc_weather.has_value());
  EXPECT_FALSE(old->dataset_version.has_value());
  RunRecord fresh = FullRecord(2);
  fresh.lattice = "paper";
  fresh.arc_model = "paper";
  fresh.estimator = "gci3";
  fresh.ladder_grids = 3;
  fresh.arc_weather = "start";
  const std::string id = *log->Insert(fresh);
  StatusOr<RunRecord> got = log->Get(id);
  ASSERT_TRUE(got.ok()) << got.status();
  EXPECT_EQ(got->lattice, "paper");
  EXPECT_EQ(got->arc_model, "paper");
  EXPECT_EQ(got->estimator, "gci3");
  EXPECT_EQ(got->ladder_grids, 3);
  EXPECT_EQ(got->arc_weather, "start");
  // Listed too, NULL and all.
  const std::vector<RunRecord> all = ListAll(*log, RunQuery{});
  ASSERT_EQ(all.size(), 2u);
  EXPECT_EQ(all[0].estimator, "gci3");
  EXPECT_FALSE(all[1].estimator.has_value());
  log.reset();
  EXPECT_EQ(QueryRaw(path, "SELECT count(*) FROM runs WHERE lattice IS NULL"), "1");
  // Same columns as a fresh file.
  const std::string fresh_path = TempDbPath("_fresh4");
  ASSERT_NE(OpenOrDie(fresh_path), nullptr);
  const char* columns =
      "SELECT group_concat(name || ':' || type || ':' || \"notnull\" || ':' || "
      "coalesce(dflt_value, ''), ',') FROM pragma_table_info('runs')";
  EXPECT_EQ(QueryRaw(path, columns), QueryRaw(fresh_path, columns));
  EXPECT_THAT(QueryRaw(path, columns), HasSubstr("ladder_grids:INTEGER:0:"));
  EXPECT_THAT(QueryRaw(path, columns), HasSubstr("arc_weather:TEXT:0:"));
}

TEST(RunLogTest, FailedMigrationLeavesVersion1Intact) {
  // A v1 file that already has a column named like a v2 addition: the ALTER fails and the whole
  // migration rolls back.
  const std::string path = TempDbPath();
  ExecRaw(path, kV1Schema);
  ExecRaw(path, "ALTER TABLE runs ADD COLUMN half_width_hours REAL");
  StatusOr<std::unique_ptr<RunLog>> log = RunLog::Open(path);
  ASSERT_FALSE(log.ok());
  EXPECT_THAT(log.status().message(), HasSubstr("migrating the schema from version 1 to 2"));
  EXPECT_THAT(log.status().message(), HasSubstr("duplicate column name"));
  EXPECT_EQ(QueryRaw(path, "PRAGMA user_version"), "1");
  EXPECT_EQ(
      QueryRaw(path, "SELECT count(*) FROM pragma_table_info('runs') WHERE name = 'transport'"),
      "0");
}

TEST(RunLogTest, RefusesNewerSchemaVersion) {
  const std::string path = TempDbPath();
  ExecRaw(path, "CREATE TABLE runs (id TEXT PRIMARY KEY, future TEXT); PRAGMA user_version = 99;");
  StatusOr<std::unique_ptr<RunLog>> log = RunLog::Open(path);
  ASSERT_FALSE(log.ok());
  EXPECT_EQ(log.status().code(), absl::StatusCode::kFailedPrecondition);
  EXPECT_THAT(log.status().message(), HasSubstr("schema version 99"));
  EXPECT_THAT(log.status().message(), HasSubstr(absl::StrCat("version ", RunLog::kSchemaVersion)));
  // Left untouched: still version 99, still in rollback-journal mode.
  EXPECT_EQ(QueryRaw(path, "PRAGMA user_version"), "99");
  EXPECT_EQ(QueryRaw(path, "PRAGMA journal_mode"), "delete");
}

TEST(RunLogTest, RefusesForeignFiles) {
  const std::string other = TempDbPath("_other");
  ExecRaw(other, "CREATE TABLE accounts (name TEXT)");
  StatusOr<std::unique_ptr<RunLog>> log = RunLog::Open(other);
  EXPECT_EQ(log.status().code(), absl::StatusCode::kFailedPrecondition);
  EXPECT_THAT(log.status().message(), HasSubstr("not a wxroute run log"));

  const std::string text = TempDbPath("_text");
  std::ofstream(text) << "this is not a database, just some text that is long enough to matter\n"
                      << std::string(200, 'z');
  log = RunLog::Open(text);
  EXPECT_EQ(log.status().code(), absl::StatusCode::kFailedPrecondition);
  EXPECT_THAT(log.status().message(), HasSubstr("file is not a database"));
  EXPECT_THAT(log.status().message(), HasSubstr(text));
}

TEST(RunLogTest, BadPathsGiveClearErrors) {
  StatusOr<std::unique_ptr<RunLog>> log = RunLog::Open(testing_support::ProcessTempDir().path());
  EXPECT_EQ(log.status().code(), absl::StatusCode::kInvalidArgument);
  EXPECT_THAT(log.status().message(), HasSubstr("is a directory"));

  log = RunLog::Open("/nonexistent/dir/x.db");
  EXPECT_EQ(log.status().code(), absl::StatusCode::kNotFound);
  EXPECT_THAT(log.status().message(), HasSubstr("directory /nonexistent/dir does not exist"));

  const std::string file = TempDbPath("_file");
  std::ofstream(file) << "x";
  log = RunLog::Open(file + "/x.db");
  EXPECT_EQ(log.status().code(), absl::StatusCode::kInvalidArgument);
  EXPECT_THAT(log.status().message(), HasSubstr("is not a directory"));

  log = RunLog::Open("");
  EXPECT_EQ(log.status().code(), absl::StatusCode::kInvalidArgument);
}

TEST_P(RunLogBackendTest, ConcurrentInsertsFromEightThreads) {
  auto log = OpenOrDie(NewStore());
  ASSERT_NE(log, nullptr);
  constexpr int kThreads = 8;
  constexpr int kPerThread = 200;
  std::vector<std::vector<std::string>> ids(kThreads);
  std::vector<int> failures(kThreads, 0);
  std::vector<std::thread> threads;
  for (int t = 0; t < kThreads; ++t) {
    threads.emplace_back([&, t] {
      for (int i = 0; i < kPerThread; ++i) {
        RunRecord r = FullRecord(t * kPerThread + i);
        r.received_unix_ms = 1'000'000 + i;  // many equal times across threads
        StatusOr<std::string> id = log->Insert(r);
        if (id.ok()) {
          ids[static_cast<size_t>(t)].push_back(*id);
        } else {
          ++failures[static_cast<size_t>(t)];
        }
        if (i % 50 == 0) (void)log->Count();  // readers interleaved with writers
      }
    });
  }
  for (std::thread& thread : threads) thread.join();
  for (int f : failures) EXPECT_EQ(f, 0);
  std::set<std::string> returned;
  for (const auto& list : ids) returned.insert(list.begin(), list.end());
  EXPECT_EQ(returned.size(), static_cast<size_t>(kThreads * kPerThread));
  EXPECT_EQ(*log->Count(), kThreads * kPerThread);

  RunQuery query;
  query.page_size = 1000;
  const std::vector<std::string> listed = Ids(ListAll(*log, query));
  EXPECT_EQ(listed.size(), static_cast<size_t>(kThreads * kPerThread));
  EXPECT_EQ(std::set<std::string>(listed.begin(), listed.end()), returned);
}

TEST_P(RunLogBackendTest, ValuesAreBoundNotSpliced) {
  const std::string path = NewStore();
  auto log = OpenOrDie(path);
  ASSERT_NE(log, nullptr);
  const std::string evil = "x'); DROP TABLE runs; --";
  RunRecord r = FullRecord(1);
  r.request_json = R"({"name":"O'Brien \"the\" sailor","note":"'); DROP TABLE runs; --","q":"''"})";
  r.route_key = evil;
  r.method = "Solve\"Route\"";
  r.status_message = "it's \"bad\"; --";
  r.peer = "' OR '1'='1";
  const std::string id = *log->Insert(r);
  r.id = id;
  r.request_json_bytes = static_cast<int64_t>(r.request_json.size());
  r.request_sha256 = Sha256Hex(r.request_json);

  StatusOr<RunRecord> got = log->Get(id);
  ASSERT_TRUE(got.ok()) << got.status();
  EXPECT_EQ(*got, r);
  EXPECT_EQ(log->Get("' OR '1'='1").status().code(), absl::StatusCode::kNotFound);

  RunQuery query;
  query.route_key = evil;
  EXPECT_EQ(Ids(log->List(query)->runs), std::vector<std::string>{id});
  query.route_key = "' OR '1'='1";
  EXPECT_TRUE(log->List(query)->runs.empty());
  RunQuery by_method;
  by_method.method = "Solve\"Route\"";
  EXPECT_EQ(log->List(by_method)->runs.size(), 1u);

  EXPECT_EQ(*log->Count(), 1);
  log.reset();
  EXPECT_EQ(sqlite() ? QueryRaw(path, "SELECT count(*) FROM runs")
                     : pg_->Query(database_, "SELECT count(*) FROM runs"),
            "1");
}

TEST_P(RunLogBackendTest, LargeRequestsAreTruncatedAtOneMebibyte) {
  auto log = OpenOrDie(NewStore());
  ASSERT_NE(log, nullptr);
  constexpr size_t kCap = 1 << 20;

  RunRecord exact = FullRecord(1);
  exact.request_json = std::string(kCap, 'a');
  StatusOr<RunRecord> got = log->Get(*log->Insert(exact));
  ASSERT_TRUE(got.ok());
  EXPECT_FALSE(got->request_json_truncated);
  EXPECT_EQ(got->request_json, exact.request_json);
  EXPECT_EQ(got->request_json_bytes, static_cast<int64_t>(kCap));

  // A 3-byte character straddles the cap: the cut drops it whole.
  RunRecord big = FullRecord(2);
  big.request_json = std::string(kCap - 1, 'b') + "\xe2\x82\xac" + std::string(1000, 'c');
  got = log->Get(*log->Insert(big));
  ASSERT_TRUE(got.ok());
  EXPECT_TRUE(got->request_json_truncated);
  EXPECT_EQ(got->request_json_bytes, static_cast<int64_t>(kCap + 1002));
  EXPECT_EQ(got->request_json, std::string(kCap - 1, 'b'));

  RunRecord huge = FullRecord(3);
  huge.request_json = std::string(3 * kCap, 'd');
  got = log->Get(*log->Insert(huge));
  ASSERT_TRUE(got.ok());
  EXPECT_TRUE(got->request_json_truncated);
  EXPECT_EQ(got->request_json.size(), kCap);
  EXPECT_EQ(got->request_json_bytes, static_cast<int64_t>(3 * kCap));
}

TEST(RunLogTest, RouteKeyFormat) {
  EXPECT_EQ(MakeRouteKey(50.12345, -1.2, 43.3, -9.0), "50.123,-1.200>43.300,-9.000");
  EXPECT_EQ(MakeRouteKey(-0.0001, 0.0, 179.9996, -179.9996), "0.000,0.000>180.000,-180.000");
}

// A child inserts and prints each id once Insert returned; SIGKILL mid-stream must lose none.
TEST_P(RunLogBackendTest, AcknowledgedRowsSurviveSigkill) {
  const std::string path = NewStore();
  ASSERT_NE(OpenOrDie(path), nullptr);  // create the schema up front
  int fds[2];
  ASSERT_EQ(pipe(fds), 0);
  const pid_t child = fork();
  ASSERT_GE(child, 0);
  if (child == 0) {
    close(fds[0]);
    StatusOr<std::unique_ptr<RunLog>> log = RunLog::Open(path);
    if (!log.ok()) _exit(2);
    for (int i = 0; i < 1'000'000; ++i) {
      StatusOr<std::string> id = (*log)->Insert(FullRecord(i));
      if (!id.ok()) _exit(3);
      const std::string line = *id + "\n";
      if (write(fds[1], line.data(), line.size()) != static_cast<ssize_t>(line.size())) _exit(4);
    }
    _exit(0);
  }
  close(fds[1]);
  std::string received;
  char buffer[4096];
  bool killed = false;
  for (;;) {
    const ssize_t n = read(fds[0], buffer, sizeof buffer);
    if (n <= 0) break;
    received.append(buffer, static_cast<size_t>(n));
    if (!killed && std::count(received.begin(), received.end(), '\n') >= 150) {
      ASSERT_EQ(kill(child, SIGKILL), 0);
      killed = true;  // keep reading what the child printed before it died
    }
  }
  close(fds[0]);
  int wait_status = 0;
  ASSERT_EQ(waitpid(child, &wait_status, 0), child);
  ASSERT_TRUE(killed);
  EXPECT_EQ(wait_status & 0x7f, SIGKILL) << "child did not die by SIGKILL: " << wait_status;

  std::vector<std::string> ids;
  size_t begin = 0;
  for (size_t end; (end = received.find('\n', begin)) != std::string::npos; begin = end + 1) {
    ids.push_back(received.substr(begin, end - begin));
  }
  ASSERT_GE(ids.size(), 150u);
  auto log = OpenOrDie(path);
  ASSERT_NE(log, nullptr);
  for (const std::string& id : ids) EXPECT_TRUE(log->Get(id).ok()) << id;
  EXPECT_GE(*log->Count(), static_cast<int64_t>(ids.size()));
  EXPECT_LE(*log->Count(), static_cast<int64_t>(ids.size()) + 1);  // at most one unprinted
}

// Group commit: 16 writers at once share transactions (fewer commits than rows), and every id
// an Insert returned is stored.
TEST_P(RunLogBackendTest, ConcurrentInsertsShareCommits) {
  auto log = OpenOrDie(NewStore());
  ASSERT_NE(log, nullptr);
  constexpr int kThreads = 16;
  constexpr int kPerThread = 100;
  std::vector<std::vector<std::string>> ids(kThreads);
  std::vector<std::thread> threads;
  for (int t = 0; t < kThreads; ++t) {
    threads.emplace_back([&, t] {
      for (int i = 0; i < kPerThread; ++i) {
        StatusOr<std::string> id = log->Insert(FullRecord(t * kPerThread + i));
        if (id.ok()) ids[static_cast<size_t>(t)].push_back(*id);
      }
    });
  }
  for (std::thread& thread : threads) thread.join();
  std::set<std::string> returned;
  for (const auto& list : ids) returned.insert(list.begin(), list.end());
  ASSERT_EQ(returned.size(), static_cast<size_t>(kThreads * kPerThread));
  for (const std::string& id : returned) ASSERT_TRUE(log->Get(id).ok()) << id;
  const RunLog::CommitStats stats = log->commit_stats();
  EXPECT_EQ(stats.rows, kThreads * kPerThread);
  // 16 writers each waiting for a synced commit: while one batch syncs the others queue.
  EXPECT_LT(stats.batches, stats.rows) << "no two inserts shared a commit";

  // A taken id in a batch fails that row only.
  RunRecord taken = FullRecord(1);
  taken.id = *returned.begin();
  std::vector<std::thread> mixed;
  std::atomic<int> ok{0}, exists{0};
  for (int t = 0; t < 8; ++t) {
    mixed.emplace_back([&, t] {
      StatusOr<std::string> id = log->Insert(t % 2 == 0 ? taken : FullRecord(t));
      if (id.ok()) ++ok;
      if (id.status().code() == absl::StatusCode::kAlreadyExists) ++exists;
    });
  }
  for (std::thread& thread : mixed) thread.join();
  EXPECT_EQ(ok.load(), 4);
  EXPECT_EQ(exists.load(), 4);
  EXPECT_EQ(*log->Count(), kThreads * kPerThread + 4);
}

// InsertAsync: every row's callback is called exactly once, after the row is committed (a
// second handle finds it from inside the callback), with Insert's outcome; rows share commits
// with each other and with Insert's; a refused record is answered at once; rows still queued
// when the log is destroyed are written first.
TEST_P(RunLogBackendTest, InsertAsyncAnswersOnceAfterTheCommit) {
  const std::string store = NewStore();
  auto log = OpenOrDie(store);
  auto other = OpenOrDie(store);
  ASSERT_NE(log, nullptr);
  ASSERT_NE(other, nullptr);
  constexpr int kRows = 400;
  std::mutex mu;
  std::map<std::string, int> answered;  // id -> callbacks
  std::atomic<int> calls{0}, missing{0}, exists{0};
  for (int i = 0; i < kRows; ++i) {
    log->InsertAsync(FullRecord(i), [&](StatusOr<std::string> id) {
      ++calls;
      if (!id.ok()) return;
      if (!other->Get(*id).ok()) ++missing;  // answered before it was durable
      std::lock_guard lock(mu);
      ++answered[*id];
    });
    if (i % 50 == 0) {
      ASSERT_TRUE(log->Insert(FullRecord(kRows + i)).ok());  // mixed with Insert
    }
  }
  // A taken id fails that row only, through its callback.
  RunRecord taken = FullRecord(1);
  taken.id = "taken-by-insert";
  ASSERT_TRUE(log->Insert(taken).ok());
  log->InsertAsync(taken, [&](StatusOr<std::string> id) {
    if (id.status().code() == absl::StatusCode::kAlreadyExists) ++exists;
  });
  // A record Insert refuses is answered at once, on this thread.
  RunRecord nan_solve = FullRecord(2);
  nan_solve.solve_ms = std::numeric_limits<double>::quiet_NaN();
  absl::Status refused;
  log->InsertAsync(nan_solve, [&](StatusOr<std::string> id) { refused = id.status(); });
  EXPECT_EQ(refused.code(), absl::StatusCode::kInvalidArgument);
  log.reset();  // writes what is still queued, then stops its writers
  EXPECT_EQ(calls.load(), kRows);
  EXPECT_EQ(missing.load(), 0);
  EXPECT_EQ(exists.load(), 1);
  ASSERT_EQ(answered.size(), static_cast<size_t>(kRows));
  for (const auto& [id, n] : answered) EXPECT_EQ(n, 1) << id;
  EXPECT_EQ(*other->Count(), kRows + kRows / 50 + 1);
}

TEST(RunLogTest, LocationsAreCheckedAndPasswordsHidden) {
  StatusOr<std::unique_ptr<RunLog>> log = RunLog::Open("mysql://u@127.0.0.1/db");
  EXPECT_EQ(log.status().code(), absl::StatusCode::kInvalidArgument);
  EXPECT_THAT(log.status().message(), HasSubstr("postgresql://"));
  log = RunLog::Open("sqlite:");
  EXPECT_EQ(log.status().code(), absl::StatusCode::kInvalidArgument);
  log = RunLog::Open("postgresql:///nohost");
  EXPECT_EQ(log.status().code(), absl::StatusCode::kInvalidArgument);
  EXPECT_THAT(log.status().message(), HasSubstr("no host"));
  auto sqlite_prefixed = OpenOrDie("sqlite:" + TempDbPath());
  ASSERT_NE(sqlite_prefixed, nullptr);
  EXPECT_STREQ(sqlite_prefixed->backend(), "sqlite");

  EXPECT_EQ(store::RedactUrl("postgresql://u:hunter2@h:5432/db"), "postgresql://u:***@h:5432/db");
  EXPECT_EQ(store::RedactUrl("postgresql://u@h/db?password=hunter2&sslmode=disable"),
            "postgresql://u@h/db?password=***&sslmode=disable");
  EXPECT_EQ(store::RedactUrl("postgres://h/db"), "postgres://h/db");
  EXPECT_EQ(store::RedactUrl("/var/lib/runs.db"), "/var/lib/runs.db");
}

// PostgreSQL only: migrations, refusals, credentials, reconnection.
class PostgresRunLogTest : public testing::Test {
 protected:
  void SetUp() override {
    if (const std::string why = testing_support::PostgresServer::SkipReason(); !why.empty()) {
      GTEST_SKIP() << why;
    }
    std::string error;
    pg_ = testing_support::PostgresServer::Shared(&error);
    ASSERT_NE(pg_, nullptr) << error;
    database_ = pg_->NewDatabase(&error);
    ASSERT_FALSE(database_.empty()) << error;
  }
  testing_support::PostgresServer* pg_ = nullptr;
  std::string database_;
};

TEST_F(PostgresRunLogTest, ServersStartingTogetherMigrateOnce) {
  const std::string url = pg_->Url(database_);
  std::vector<std::thread> threads;
  std::vector<Status> results(8);
  for (size_t i = 0; i < results.size(); ++i) {
    threads.emplace_back([&, i] {
      StatusOr<std::unique_ptr<RunLog>> log =
          RunLog::Open(url, testing_support::PostgresServer::kPassword);
      results[i] = log.status();
      if (log.ok() && (*log)->schema_version() != RunLog::kSchemaVersion) {
        results[i] = absl::InternalError("wrong version");
      }
    });
  }
  for (std::thread& t : threads) t.join();
  for (const Status& s : results) EXPECT_TRUE(s.ok()) << s;
  EXPECT_EQ(pg_->Query(database_, "SELECT count(*) FROM schema_version"), "1");
  EXPECT_EQ(pg_->Query(database_, "SELECT version FROM schema_version WHERE component = 'run_log'"),
            "6");
  // The same columns as the SQLite schema, in the same order.
  EXPECT_EQ(pg_->Query(database_,
                       "SELECT string_agg(column_name, ', ' ORDER BY ordinal_position) FROM "
                       "information_schema.columns WHERE table_name = 'runs'"),
            "id, method, received_unix_ms, started_unix_ms, finished_unix_ms, peer, request_json, "
            "status_code, status_message, route_key, voyage_hours, gci_fine, convergence, grids, "
            "arcs, solve_ms, dataset_id, dataset_sha256, polar_id, polar_sha256, server_version, "
            "transport, half_width_hours, request_json_truncated, request_json_bytes, "
            "request_sha256, lattice, arc_model, estimator, ladder_grids, arc_weather, "
            "dataset_version");
}

TEST_F(PostgresRunLogTest, RefusesNewerSchemaAndForeignDatabases) {
  ASSERT_NE(OpenOrDie(pg_->UrlWithPassword(database_)), nullptr);
  std::string error;
  const int newer = RunLog::kSchemaVersion + 1;
  ASSERT_TRUE(
      pg_->Sql(database_, absl::StrCat("UPDATE schema_version SET version = ", newer), &error))
      << error;
  StatusOr<std::unique_ptr<RunLog>> log = RunLog::Open(pg_->UrlWithPassword(database_));
  EXPECT_EQ(log.status().code(), absl::StatusCode::kFailedPrecondition);
  EXPECT_THAT(log.status().message(), HasSubstr(absl::StrCat("schema version ", newer)));
  EXPECT_THAT(log.status().message(), HasSubstr(absl::StrCat("version ", RunLog::kSchemaVersion)));

  const std::string other = pg_->NewDatabase(&error);
  ASSERT_TRUE(pg_->Sql(other, "CREATE TABLE runs (x integer)", &error)) << error;
  log = RunLog::Open(pg_->UrlWithPassword(other));
  EXPECT_EQ(log.status().code(), absl::StatusCode::kFailedPrecondition);
  EXPECT_THAT(log.status().message(), HasSubstr("not a wxroute run_log"));
  // Refused and left as it was: no schema_version table was kept.
  EXPECT_EQ(pg_->Query(other, "SELECT to_regclass('schema_version') IS NULL"), "t");
}

TEST_F(PostgresRunLogTest, PasswordsNeverAppearAndUnreachableIsUnavailable) {
  const std::string secret = testing_support::PostgresServer::kPassword;
  auto log = OpenOrDie(pg_->UrlWithPassword(database_));
  ASSERT_NE(log, nullptr);
  EXPECT_STREQ(log->backend(), "postgresql");
  EXPECT_THAT(log->path(), Not(HasSubstr(secret)));
  EXPECT_THAT(log->path(), HasSubstr(":***@127.0.0.1"));
  // The password given apart from the URL, and a wrong one.
  auto apart = RunLog::Open(pg_->Url(database_), secret);
  EXPECT_TRUE(apart.ok()) << apart.status();
  auto wrong = RunLog::Open(absl::StrCat("postgresql://wxroute:not-", secret,
                                         "@127.0.0.1:", pg_->port(), "/", database_));
  EXPECT_FALSE(wrong.ok());
  EXPECT_THAT(wrong.status().message(), HasSubstr("password authentication failed"));
  EXPECT_THAT(wrong.status().message(), Not(HasSubstr(secret)));
  // Nothing listens on a port just released.
  int port = 0;
  {
    const int fd = socket(AF_INET, SOCK_STREAM, 0);
    sockaddr_in addr{};
    addr.sin_family = AF_INET;
    addr.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
    socklen_t len = sizeof addr;
    ASSERT_EQ(bind(fd, reinterpret_cast<sockaddr*>(&addr), sizeof addr), 0);
    ASSERT_EQ(getsockname(fd, reinterpret_cast<sockaddr*>(&addr), &len), 0);
    port = ntohs(addr.sin_port);
    close(fd);
  }
  auto unreachable = RunLog::Open(absl::StrCat("postgresql://wxroute@127.0.0.1:", port, "/x"));
  EXPECT_EQ(unreachable.status().code(), absl::StatusCode::kUnavailable) << unreachable.status();
}

TEST_F(PostgresRunLogTest, NulBytesAreReplacedSinceTextCannotHoldThem) {
  auto log = OpenOrDie(pg_->UrlWithPassword(database_));
  ASSERT_NE(log, nullptr);
  RunRecord r = FullRecord(1);
  r.request_json = std::string("{\"a\":\"x\0y\"}", 11);
  r.status_message = std::string("bad\0byte", 8);
  StatusOr<std::string> id = log->Insert(r);
  ASSERT_TRUE(id.ok()) << id.status();
  StatusOr<RunRecord> got = log->Get(*id);
  ASSERT_TRUE(got.ok()) << got.status();
  EXPECT_EQ(got->request_json, "{\"a\":\"x\xEF\xBF\xBDy\"}");
  EXPECT_TRUE(got->request_json_truncated);
  EXPECT_EQ(got->request_json_bytes, 11);
  EXPECT_EQ(got->request_sha256, Sha256Hex(r.request_json));
  EXPECT_EQ(got->status_message,
            "bad\xEF\xBF\xBD"
            "byte");
}

// The database restarted under load: inserts fail with Unavailable while it is down, the log
// reconnects by itself, and every acknowledged row is there.
TEST_F(PostgresRunLogTest, DatabaseRestartMidLoadLosesNothingAcknowledged) {
  auto log = OpenOrDie(pg_->UrlWithPassword(database_));
  ASSERT_NE(log, nullptr);
  std::atomic<bool> stop{false};
  std::mutex mu;
  std::vector<std::string> acknowledged;
  std::map<absl::StatusCode, int> failures;
  std::vector<std::thread> writers;
  for (int t = 0; t < 4; ++t) {
    writers.emplace_back([&, t] {
      for (int i = 0; !stop.load(); ++i) {
        StatusOr<std::string> id = log->Insert(FullRecord(t * 1'000'000 + i));
        std::lock_guard<std::mutex> lock(mu);
        if (id.ok()) {
          acknowledged.push_back(*id);
        } else {
          ++failures[id.status().code()];
          std::this_thread::sleep_for(std::chrono::milliseconds(5));
        }
      }
    });
  }
  auto acknowledged_count = [&] {
    std::lock_guard<std::mutex> lock(mu);
    return acknowledged.size();
  };
  auto wait_for_more = [&](size_t than) {
    for (int i = 0; i < 2000 && acknowledged_count() < than + 50; ++i) {
      std::this_thread::sleep_for(std::chrono::milliseconds(10));
    }
    return acknowledged_count() >= than + 50;
  };
  ASSERT_TRUE(wait_for_more(0));
  pg_->Stop();
  // While it is down every insert fails, as Unavailable.
  const size_t during = acknowledged_count();
  std::this_thread::sleep_for(std::chrono::milliseconds(300));
  EXPECT_EQ(acknowledged_count(), during);
  std::string error;
  ASSERT_TRUE(pg_->Restart(&error)) << error;
  EXPECT_TRUE(wait_for_more(acknowledged_count())) << "the log did not reconnect";
  stop = true;
  for (std::thread& t : writers) t.join();

  EXPECT_GT(failures[absl::StatusCode::kUnavailable], 0);
  for (const auto& [code, n] : failures) {
    EXPECT_EQ(code, absl::StatusCode::kUnavailable) << n << " inserts failed otherwise";
  }
  std::set<std::string> stored;
  RunQuery all;
  all.page_size = 1000;
  for (const RunRecord& r : ListAll(*log, all)) stored.insert(r.id);
  for (const std::string& id : acknowledged) EXPECT_EQ(stored.count(id), 1u) << id;
}

}  // namespace
}  // namespace wxroute::server
