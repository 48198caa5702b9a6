// The study store's behaviour on both backends: a SQLite file and a database of a real
// PostgreSQL server (tests/pg_fixture.h; the PostgreSQL cases skip, saying why, only when it is
// not installed).
#include <gmock/gmock.h>
#include <gtest/gtest.h>
#include <sqlite3.h>

#include <algorithm>
#include <cmath>
#include <limits>
#include <mutex>
#include <set>
#include <string>
#include <thread>
#include <vector>

#include "store/study_store.h"
#include "tests/pg_fixture.h"
#include "tests/temp_dir.h"

namespace wxroute::store {
namespace {

using ::testing::HasSubstr;

class StudyStoreTest : public testing_support::StoreBackendTest {
 protected:
  // A new, empty store location (the password passed apart for PostgreSQL).
  std::string NewLocation() {
    last_location_ =
        sqlite() ? testing_support::ProcessTempDir().File(absl::StrCat("s", ++files_, ".db"))
                 : pg_->Url(NewDatabase());
    return last_location_;
  }
  std::unique_ptr<StudyStore> OpenOrDie(const std::string& location) {
    auto store =
        StudyStore::Open(location, sqlite() ? "" : testing_support::PostgresServer::kPassword);
    EXPECT_TRUE(store.ok()) << store.status();
    return store.ok() ? *std::move(store) : nullptr;
  }

  std::string last_location_;    // the latest NewLocation()
  static inline int files_ = 0;  // one file per store in the process's directory
};

INSTANTIATE_TEST_SUITE_P(Backends, StudyStoreTest, testing::Values("sqlite", "postgresql"),
                         StudyStoreTest::Name);

StudyRow Row(const std::string& id, int64_t created) {
  StudyRow r;
  r.id = id;
  r.spec_json = R"({"name":"it's a \"test\""})";
  r.origin = "server";
  r.created_unix_ms = created;
  return r;
}

StudySample Sample(int32_t departure, int32_t factor, int grids) {
  StudySample s;
  s.departure = departure;
  s.factor = factor;
  s.stop = RefineStop::kTargetMet;
  for (int g = 0; g < grids; ++g) {
    StudyGridResult r;
    r.dn_nm = 20.0 / (g + 1);
    r.reachable = g != 1;
    r.voyage_hours = r.reachable ? 100.125 + g + departure : HUGE_VAL;
    r.arcs = int64_t{1} << (33 + g);
    r.solve_ms = 0.1 + g;
    s.grids.push_back(r);
  }
  return s;
}

TEST_P(StudyStoreTest, StudiesAreCreatedOnceAndUpdated) {
  auto store = OpenOrDie(NewLocation());
  ASSERT_NE(store, nullptr);
  EXPECT_EQ(*store->CreateIfAbsent(Row("b", 2000)), true);
  EXPECT_EQ(*store->CreateIfAbsent(Row("b", 5000)), false);
  EXPECT_EQ(*store->CreateIfAbsent(Row("a", 1000)), true);
  EXPECT_EQ(*store->CreateIfAbsent(Row("c", 2000)), true);

  StatusOr<StudyRow> b = store->Get("b");
  ASSERT_TRUE(b.ok()) << b.status();
  EXPECT_EQ(b->spec_json, R"({"name":"it's a \"test\""})");
  EXPECT_EQ(b->state, "queued");
  EXPECT_EQ(b->created_unix_ms, 2000);
  EXPECT_GT(b->updated_unix_ms, 0);
  StatusOr<StudyRow> missing = store->Get("nope");
  EXPECT_EQ(missing.status().code(), absl::StatusCode::kNotFound);
  EXPECT_THAT(missing.status().message(), HasSubstr("nope"));

  // Newest first, then by id.
  StatusOr<std::vector<StudyRow>> list = store->List();
  ASSERT_TRUE(list.ok());
  std::vector<std::string> ids;
  for (const StudyRow& r : *list) ids.push_back(r.id);
  EXPECT_EQ(ids, (std::vector<std::string>{"b", "c", "a"}));

  EXPECT_TRUE(store->SetState("b", "failed", "it broke").ok());
  EXPECT_TRUE(store->SetClient("b", "127.0.0.1:1,127.0.0.1:2", "/out").ok());
  EXPECT_TRUE(store->SetOrigin("b", "client").ok());
  b = store->Get("b");
  EXPECT_EQ(b->state, "failed");
  EXPECT_EQ(b->error, "it broke");
  EXPECT_EQ(b->servers, "127.0.0.1:1,127.0.0.1:2");
  EXPECT_EQ(b->out_dir, "/out");
  EXPECT_EQ(b->origin, "client");
  EXPECT_EQ(store->SetState("nope", "done").code(), absl::StatusCode::kNotFound);
}

TEST_P(StudyStoreTest, ResultsAreStoredOnceAndLoadBack) {
  const std::string location = NewLocation();
  auto store = OpenOrDie(location);
  ASSERT_NE(store, nullptr);
  ASSERT_TRUE(*store->CreateIfAbsent(Row("s", 1)));
  StudySample failed;
  failed.departure = 2;
  failed.factor = 0;
  failed.stop = RefineStop::kError;
  failed.error = "no wind data at 2000-07-09";
  const std::vector<StudySample> first = {Sample(0, 0, 3), Sample(0, 1, 3), Sample(1, 0, 2),
                                          failed};
  EXPECT_EQ(*store->Put("s", first), 3 + 3 + 2 + 1);
  const int64_t stamp = store->Get("s")->updated_unix_ms;
  // Again, with one new sample: only its rows are new, the old ones are kept as they were.
  std::vector<StudySample> again = first;
  again[0].grids[0].voyage_hours = 1;  // ignored: stored already
  again.push_back(Sample(1, 1, 3));
  EXPECT_EQ(*store->Put("s", again), 3);
  EXPECT_GT(store->Get("s")->updated_unix_ms, stamp);

  StatusOr<std::vector<StudySample>> all = store->Load("s");
  ASSERT_TRUE(all.ok()) << all.status();
  ASSERT_EQ(all->size(), 5u);
  const StudySample& s00 = (*all)[0];
  EXPECT_EQ(s00.departure, 0);
  EXPECT_EQ(s00.factor, 0);
  EXPECT_EQ(s00.stop, RefineStop::kTargetMet);
  ASSERT_EQ(s00.grids.size(), 3u);
  EXPECT_EQ(s00.grids[0].voyage_hours, 100.125);
  EXPECT_EQ(s00.grids[0].dn_nm, 20.0);
  EXPECT_EQ(s00.grids[2].dn_nm, 20.0 / 3);  // bit for bit
  EXPECT_FALSE(s00.grids[1].reachable);
  EXPECT_EQ(s00.grids[1].voyage_hours, std::numeric_limits<double>::infinity());
  EXPECT_EQ(s00.grids[2].arcs, int64_t{1} << 35);
  const StudySample& f = (*all)[4];
  EXPECT_EQ(f.departure, 2);
  EXPECT_TRUE(f.grids.empty());
  EXPECT_EQ(f.stop, RefineStop::kError);
  EXPECT_EQ(f.error, "no wind data at 2000-07-09");

  StatusOr<std::vector<StudySample>> one = store->Load("s", 1, 2);
  ASSERT_TRUE(one.ok());
  EXPECT_EQ(one->size(), 2u);
  EXPECT_EQ(*store->CompleteDepartures("s", 2), (std::set<int32_t>{0, 1}));
  EXPECT_EQ(*store->CompleteDepartures("s", 1), (std::set<int32_t>{0, 1, 2}));
  EXPECT_EQ(*store->CountSolves("s"), 3 + 3 + 2 + 3);
  EXPECT_EQ(*store->CountSolves("s", 5), 3 + 3 + 2 + 3 + 5);
  EXPECT_EQ(*store->CountSolves("other"), 0);

  // Reopened: everything is still there.
  store.reset();
  store = OpenOrDie(location);
  ASSERT_NE(store, nullptr);
  EXPECT_EQ(store->Load("s")->size(), 5u);
}

TEST_P(StudyStoreTest, ConcurrentPutsStoreEachRowOnce) {
  const std::string location = NewLocation();
  auto a = OpenOrDie(location);
  auto b = OpenOrDie(location);  // a second process's handle on the same store
  ASSERT_NE(a, nullptr);
  ASSERT_NE(b, nullptr);
  ASSERT_TRUE(*a->CreateIfAbsent(Row("s", 1)));
  std::vector<StudySample> samples;
  for (int d = 0; d < 30; ++d) samples.push_back(Sample(d, 0, 2));
  int64_t added_a = 0, added_b = 0;
  std::thread ta([&] { added_a = *a->Put("s", samples); });
  std::thread tb([&] { added_b = *b->Put("s", samples); });
  ta.join();
  tb.join();
  EXPECT_EQ(added_a + added_b, 60);
  EXPECT_EQ(*b->CountSolves("s"), 60);
}

// Chunk leases: the first claim makes the chunks; a chunk leased to one owner is not claimed by
// another until its lease expires; a renewal fails once the lease is taken over or the study is
// no longer running; a released chunk is claimable at once; finishing every chunk makes the study
// done. Concurrent claimers never get the same chunk.
TEST_P(StudyStoreTest, ChunksAreLeasedToOneOwnerAtATime) {
  auto store = OpenOrDie(NewLocation());
  ASSERT_NE(store, nullptr);
  StudyRow row = Row("s1", 1);
  row.state = "running";
  ASSERT_TRUE(store->CreateIfAbsent(row).ok());
  EXPECT_THAT(store->StudiesToTake().value(), testing::ElementsAre("s1"));  // not yet chunked
  // 20 departures in chunks of 8: [0,8) [8,16) [16,20).
  auto a0 = store->ClaimChunk("s1", 20, 8, "a", 60'000);
  ASSERT_TRUE(a0.ok()) << a0.status();
  ASSERT_TRUE(a0->has_value());
  EXPECT_EQ((*a0)->chunk, 0);
  EXPECT_EQ((*a0)->begin, 0);
  EXPECT_EQ((*a0)->end, 8);
  auto b1 = store->ClaimChunk("s1", 20, 8, "b", 60'000);
  ASSERT_TRUE(b1.ok() && b1->has_value());
  EXPECT_EQ((*b1)->chunk, 1);
  // A short lease, expired at once: taken over, and the first owner's renewal then fails.
  auto c2 = store->ClaimChunk("s1", 20, 8, "c", -1);
  ASSERT_TRUE(c2.ok() && c2->has_value());
  EXPECT_EQ((*c2)->chunk, 2);
  EXPECT_EQ((*c2)->end, 20);
  EXPECT_THAT(store->StudiesToTake().value(), testing::ElementsAre("s1"));  // chunk 2 expired
  auto a2 = store->ClaimChunk("s1", 20, 8, "a", 60'000);
  ASSERT_TRUE(a2.ok() && a2->has_value());
  EXPECT_EQ((*a2)->chunk, 2);
  EXPECT_FALSE(store->RenewChunk("s1", 2, "c", 60'000).value());
  EXPECT_TRUE(store->RenewChunk("s1", 2, "a", 60'000).value());
  EXPECT_TRUE(store->StudiesToTake().value().empty());  // every chunk held
  auto none = store->ClaimChunk("s1", 20, 8, "d", 60'000);
  ASSERT_TRUE(none.ok());
  EXPECT_FALSE(none->has_value());
  // Released: claimable at once.
  ASSERT_TRUE(store->ReleaseChunk("s1", 1, "b").ok());
  auto d1 = store->ClaimChunk("s1", 20, 8, "d", 60'000);
  ASSERT_TRUE(d1.ok() && d1->has_value());
  EXPECT_EQ((*d1)->chunk, 1);
  // Not done until every chunk is finished.
  ASSERT_TRUE(store->FinishChunk("s1", 0, "a").ok());
  ASSERT_TRUE(store->FinishChunk("s1", 1, "d").ok());
  EXPECT_FALSE(store->MarkDoneIfComplete("s1").value());
  EXPECT_EQ(store->Get("s1")->state, "running");
  ASSERT_TRUE(store->FinishChunk("s1", 2, "a").ok());
  EXPECT_FALSE(store->RenewChunk("s1", 2, "a", 60'000).value());            // finished
  EXPECT_THAT(store->StudiesToTake().value(), testing::ElementsAre("s1"));  // to mark done
  EXPECT_TRUE(store->MarkDoneIfComplete("s1").value());
  EXPECT_EQ(store->Get("s1")->state, "done");
  EXPECT_TRUE(store->StudiesToTake().value().empty());

  // Cancelled: renewals fail and nothing is claimed.
  StudyRow other = Row("s2", 2);
  other.state = "running";
  ASSERT_TRUE(store->CreateIfAbsent(other).ok());
  ASSERT_TRUE(store->ClaimChunk("s2", 3, 8, "a", 60'000).value().has_value());
  EXPECT_TRUE(store->RenewChunk("s2", 0, "a", 60'000).value());
  ASSERT_TRUE(store->SetState("s2", "cancelled").ok());
  EXPECT_FALSE(store->RenewChunk("s2", 0, "a", 60'000).value());
  ASSERT_TRUE(store->ReleaseChunk("s2", 0, "a").ok());
  EXPECT_FALSE(store->ClaimChunk("s2", 3, 8, "b", 60'000).value().has_value());
  EXPECT_TRUE(store->StudiesToTake().value().empty());
  EXPECT_EQ(store->ClaimChunk("s2", 0, 8, "b", 60'000).status().code(),
            absl::StatusCode::kInvalidArgument);

  // Concurrent claimers, each with a connection of its own: 32 chunks, each claimed once.
  StudyRow many = Row("s3", 3);
  many.state = "running";
  ASSERT_TRUE(store->CreateIfAbsent(many).ok());
  std::vector<std::unique_ptr<StudyStore>> stores;
  for (int i = 0; i < 4; ++i) {
    stores.push_back(OpenOrDie(last_location_));
    ASSERT_NE(stores.back(), nullptr);
  }
  std::mutex mu;
  std::vector<int32_t> claimed;
  std::vector<std::thread> threads;
  for (int i = 0; i < 4; ++i) {
    threads.emplace_back([&, i] {
      StudyStore* s = stores[size_t(i)].get();
      while (true) {
        auto c = s->ClaimChunk("s3", 256, 8, absl::StrCat("t", i), 60'000);
        if (!c.ok() || !c->has_value()) break;
        std::lock_guard lock(mu);
        claimed.push_back((*c)->chunk);
      }
    });
  }
  for (std::thread& t : threads) t.join();
  std::sort(claimed.begin(), claimed.end());
  ASSERT_EQ(claimed.size(), 32u);
  for (int i = 0; i < 32; ++i) EXPECT_EQ(claimed[size_t(i)], i);
}

TEST_P(StudyStoreTest, ReleasingAllLeasesMakesEveryUnfinishedChunkClaimable) {
  auto store = OpenOrDie(NewLocation());
  ASSERT_NE(store, nullptr);
  StudyRow row = Row("s1", 1);
  row.state = "running";
  ASSERT_TRUE(store->CreateIfAbsent(row).ok());
  // 24 departures: chunks 0-2; chunk 0 finished, 1 and 2 held for an hour by a process gone.
  ASSERT_TRUE(store->ClaimChunk("s1", 24, 8, "gone", 3'600'000).value().has_value());
  ASSERT_TRUE(store->FinishChunk("s1", 0, "gone").ok());
  ASSERT_TRUE(store->ClaimChunk("s1", 24, 8, "gone", 3'600'000).value().has_value());
  ASSERT_TRUE(store->ClaimChunk("s1", 24, 8, "gone", 3'600'000).value().has_value());
  EXPECT_FALSE(store->ClaimChunk("s1", 24, 8, "new", 60'000).value().has_value());
  ASSERT_TRUE(store->ReleaseAllLeases().ok());
  std::vector<int32_t> claimed;
  while (true) {
    auto c = store->ClaimChunk("s1", 24, 8, "new", 60'000);
    ASSERT_TRUE(c.ok()) << c.status();
    if (!c->has_value()) break;
    claimed.push_back((*c)->chunk);
  }
  EXPECT_THAT(claimed, testing::ElementsAre(1, 2));  // the finished one stays finished
  EXPECT_FALSE(store->RenewChunk("s1", 1, "gone", 60'000).value());
  EXPECT_TRUE(store->RenewChunk("s1", 1, "new", 60'000).value());
}

TEST_P(StudyStoreTest, RefusesNewerSchemas) {
  const std::string location = NewLocation();
  ASSERT_NE(OpenOrDie(location), nullptr);
  if (sqlite()) {
    sqlite3* db = nullptr;
    ASSERT_EQ(sqlite3_open(location.c_str(), &db), SQLITE_OK);
    EXPECT_EQ(sqlite3_exec(db, "PRAGMA user_version = 5", nullptr, nullptr, nullptr), SQLITE_OK);
    sqlite3_close(db);
  } else {
    std::string error;
    ASSERT_TRUE(pg_->Sql(
        database_, "UPDATE schema_version SET version = 5 WHERE component = 'study_store'", &error))
        << error;
  }
  auto store =
      StudyStore::Open(location, sqlite() ? "" : testing_support::PostgresServer::kPassword);
  EXPECT_EQ(store.status().code(), absl::StatusCode::kFailedPrecondition);
  EXPECT_THAT(store.status().message(), HasSubstr("schema version 5"));
}

// The dataset versions a study solved on: recorded once each, in the order first used.
TEST_P(StudyStoreTest, RecordsTheDatasetVersionsSolvedOn) {
  auto store = OpenOrDie(NewLocation());
  ASSERT_NE(store, nullptr);
  StudyRow row = Row("v", 1000);
  row.dataset_version = "gfs-2017090600";
  ASSERT_TRUE(*store->CreateIfAbsent(row));
  ASSERT_TRUE(*store->CreateIfAbsent(Row("w", 1000)));
  EXPECT_EQ(store->Get("v")->dataset_version, "gfs-2017090600");
  EXPECT_EQ(store->Get("w")->dataset_version, "");
  ASSERT_TRUE(store->AddDatasetVersion("v", "gfs-2017090600").ok());
  ASSERT_TRUE(store->AddDatasetVersion("v", "").ok());  // generated weather: nothing
  EXPECT_EQ(store->Get("v")->dataset_version, "gfs-2017090600");
  ASSERT_TRUE(store->AddDatasetVersion("v", "gfs-2017090606").ok());
  ASSERT_TRUE(store->AddDatasetVersion("v", "gfs-2017090600").ok());
  EXPECT_EQ(store->Get("v")->dataset_version, "gfs-2017090600,gfs-2017090606");
  ASSERT_TRUE(store->AddDatasetVersion("w", "tahiti-2000-07").ok());
  EXPECT_EQ(store->Get("w")->dataset_version, "tahiti-2000-07");
  auto all = store->List();
  ASSERT_TRUE(all.ok());
  ASSERT_EQ(all->size(), 2u);
  const Status missing = store->AddDatasetVersion("nope", "x");
  EXPECT_EQ(missing.code(), absl::StatusCode::kNotFound);
  EXPECT_THAT(missing.message(), HasSubstr("nope"));
}

// A schema 1 store (made by taking versions 2 and 3 off again) migrates on open, keeping
// its studies, on both backends (the next test upgrades a hand-made schema 1 SQLite file).
TEST_P(StudyStoreTest, SchemaOneMigratesKeepingItsStudies) {
  const std::string location = NewLocation();
  ASSERT_NE(OpenOrDie(location), nullptr);
  const char* insert =
      "INSERT INTO studies (id, spec_json, origin, state, created_unix_ms, updated_unix_ms) "
      "VALUES ('old', '{}', 'server', 'done', 5, 6)";
  if (sqlite()) {
    sqlite3* db = nullptr;
    ASSERT_EQ(sqlite3_open(location.c_str(), &db), SQLITE_OK);
    const std::string sql = absl::StrCat(
        "ALTER TABLE studies DROP COLUMN dataset_version; DROP TABLE study_leases; "
        "PRAGMA user_version = 1; ",
        insert);
    EXPECT_EQ(sqlite3_exec(db, sql.c_str(), nullptr, nullptr, nullptr), SQLITE_OK)
        << sqlite3_errmsg(db);
    sqlite3_close(db);
  } else {
    std::string error;
    ASSERT_TRUE(pg_->Sql(database_,
                         absl::StrCat("ALTER TABLE studies DROP COLUMN dataset_version; "
                                      "DROP TABLE study_leases; "
                                      "UPDATE schema_version SET version = 1 WHERE component = "
                                      "'study_store'; ",
                                      insert),
                         &error))
        << error;
  }
  auto store = OpenOrDie(location);
  ASSERT_NE(store, nullptr);
  auto old = store->Get("old");
  ASSERT_TRUE(old.ok()) << old.status();
  EXPECT_EQ(old->state, "done");
  EXPECT_EQ(old->dataset_version, "");
  ASSERT_TRUE(store->AddDatasetVersion("old", "tahiti-2000-07").ok());
  EXPECT_EQ(store->Get("old")->dataset_version, "tahiti-2000-07");
}

// A schema 3 store (before ensemble members: study_results without the member column, keyed by
// departure, factor and grid) migrates once on open on both backends: its rows load as member 0,
// and rows of other members of the same departure, factor and grid are then stored beside them.
TEST_P(StudyStoreTest, SchemaThreeGainsTheMemberColumnOnce) {
  const std::string location = NewLocation();
  {
    auto store = OpenOrDie(location);
    ASSERT_NE(store, nullptr);
    ASSERT_TRUE(*store->CreateIfAbsent(Row("old", 1000)));
    ASSERT_EQ(*store->Put("old", {Sample(0, 0, 3), Sample(0, 1, 3), Sample(1, 0, 2)}), 8);
  }
  if (sqlite()) {
    sqlite3* db = nullptr;
    ASSERT_EQ(sqlite3_open(location.c_str(), &db), SQLITE_OK);
    const char* sql = R"sql(
CREATE TABLE r3 (
  study_id TEXT NOT NULL, departure INTEGER NOT NULL, factor INTEGER NOT NULL,
  grid INTEGER NOT NULL, dn_nm REAL NOT NULL, reachable INTEGER NOT NULL, voyage_hours REAL,
  arcs INTEGER NOT NULL, solve_ms REAL NOT NULL, stop TEXT NOT NULL, error TEXT NOT NULL,
  PRIMARY KEY (study_id, departure, factor, grid)) WITHOUT ROWID;
INSERT INTO r3 SELECT study_id, departure, factor, grid, dn_nm, reachable, voyage_hours, arcs,
  solve_ms, stop, error FROM study_results;
DROP TABLE study_results;
ALTER TABLE r3 RENAME TO study_results;
PRAGMA user_version = 3;
)sql";
    EXPECT_EQ(sqlite3_exec(db, sql, nullptr, nullptr, nullptr), SQLITE_OK) << sqlite3_errmsg(db);
    sqlite3_close(db);
  } else {
    std::string error;
    ASSERT_TRUE(pg_->Sql(database_,
                         "ALTER TABLE study_results DROP COLUMN member; ALTER TABLE study_results "
                         "ADD PRIMARY KEY (study_id, departure, factor, grid); UPDATE "
                         "schema_version SET version = 3 WHERE component = 'study_store'",
                         &error))
        << error;
  }
  for (int open = 0; open < 2; ++open) {  // the second open finds version 4: nothing redone
    auto store = OpenOrDie(location);
    ASSERT_NE(store, nullptr);
    auto rows = store->Load("old");
    ASSERT_TRUE(rows.ok()) << rows.status();
    ASSERT_EQ(rows->size(), open == 0 ? 3u : 5u);
    for (const StudySample& s : *rows) {
      if (s.departure == 0 && s.factor == 0 && s.member == 0) {
        ASSERT_EQ(s.grids.size(), 3u);
        EXPECT_EQ(s.grids[0].voyage_hours, 100.125);
        EXPECT_EQ(s.grids[2].arcs, int64_t{1} << 35);
      }
    }
    EXPECT_EQ(*store->CompleteDepartures("old", 2), (std::set<int32_t>{0}));
    if (open == 0) {
      // Members 1 and 2 of departure 0, factor 0: new rows beside member 0's.
      StudySample m1 = Sample(0, 0, 3), m2 = Sample(0, 0, 3);
      m1.member = 1;
      m2.member = 2;
      m2.grids[0].voyage_hours = 7.5;
      ASSERT_EQ(*store->Put("old", {m1, m2, Sample(0, 0, 3)}), 6);
    } else {
      // By departure, member, then factor.
      EXPECT_EQ((*rows)[1].member, 0);
      EXPECT_EQ((*rows)[1].factor, 1);
      EXPECT_EQ((*rows)[2].member, 1);
      EXPECT_EQ((*rows)[3].member, 2);
      EXPECT_EQ((*rows)[3].grids[0].voyage_hours, 7.5);
      // Departure 0 has 4 samples (members 0-2 at factor 0, member 0 at factor 1).
      EXPECT_EQ(*store->CompleteDepartures("old", 4), (std::set<int32_t>{0}));
      EXPECT_EQ(*store->CompleteDepartures("old", 5), (std::set<int32_t>{}));
    }
  }
}

// A schema 1 SQLite store (before dataset versions) is upgraded in place: its studies keep
// everything and have no version until they run again.
TEST(StudyStoreUpgrade, SqliteSchemaOneGainsDatasetVersions) {
  const std::string path = testing_support::ProcessTempDir().File("schema1.db");
  sqlite3* db = nullptr;
  ASSERT_EQ(sqlite3_open(path.c_str(), &db), SQLITE_OK);
  const char* v1 = R"sql(
CREATE TABLE studies (
  id TEXT PRIMARY KEY NOT NULL, spec_json TEXT NOT NULL, origin TEXT NOT NULL,
  state TEXT NOT NULL, error TEXT NOT NULL DEFAULT '', servers TEXT NOT NULL DEFAULT '',
  out_dir TEXT NOT NULL DEFAULT '', created_unix_ms INTEGER NOT NULL,
  updated_unix_ms INTEGER NOT NULL);
CREATE TABLE study_results (
  study_id TEXT NOT NULL, departure INTEGER NOT NULL, factor INTEGER NOT NULL,
  grid INTEGER NOT NULL, dn_nm REAL NOT NULL, reachable INTEGER NOT NULL, voyage_hours REAL,
  arcs INTEGER NOT NULL, solve_ms REAL NOT NULL, stop TEXT NOT NULL, error TEXT NOT NULL,
  PRIMARY KEY (study_id, departure, factor, grid)) WITHOUT ROWID;
INSERT INTO studies VALUES ('old', '{}', 'server', 'done', '', '', '', 5, 6);
PRAGMA user_version = 1;
)sql";
  ASSERT_EQ(sqlite3_exec(db, v1, nullptr, nullptr, nullptr), SQLITE_OK) << sqlite3_errmsg(db);
  sqlite3_close(db);
  auto store = StudyStore::Open(path);
  ASSERT_TRUE(store.ok()) << store.status();
  auto old = (*store)->Get("old");
  ASSERT_TRUE(old.ok()) << old.status();
  EXPECT_EQ(old->state, "done");
  EXPECT_EQ(old->created_unix_ms, 5);
  EXPECT_EQ(old->dataset_version, "");
  ASSERT_TRUE((*store)->AddDatasetVersion("old", "tahiti-2000-07").ok());
  EXPECT_EQ((*store)->Get("old")->dataset_version, "tahiti-2000-07");
  store->reset();
  // Opened again: the current version, nothing redone.
  ASSERT_EQ(sqlite3_open(path.c_str(), &db), SQLITE_OK);
  sqlite3_stmt* q = nullptr;
  ASSERT_EQ(sqlite3_prepare_v2(db, "PRAGMA user_version", -1, &q, nullptr), SQLITE_OK);
  ASSERT_EQ(sqlite3_step(q), SQLITE_ROW);
  EXPECT_EQ(sqlite3_column_int(q, 0), StudyStore::kSchemaVersion);
  sqlite3_finalize(q);
  sqlite3_close(db);
  auto again = StudyStore::Open(path);
  ASSERT_TRUE(again.ok()) << again.status();
  EXPECT_EQ((*again)->Get("old")->dataset_version, "tahiti-2000-07");
}

}  // namespace
}  // namespace wxroute::store
