// The server's data cache: hits and misses, the memory cap's LRU eviction, reloading changed
// files, PutPolar's checks and atomic write, listings, and one load for concurrent first
// requests.
#include <sys/stat.h>
#include <time.h>
#include <unistd.h>

#include <algorithm>
#include <atomic>
#include <chrono>
#include <filesystem>
#include <fstream>
#include <latch>
#include <set>
#include <sstream>
#include <string>
#include <thread>
#include <vector>

#include "absl/strings/str_cat.h"
#include "absl/strings/str_split.h"
#include "core/polar/polar_io.h"
#include "gmock/gmock.h"
#include "gtest/gtest.h"
#include "server/data_cache.h"
#include "tests/temp_dir.h"

namespace wxroute::server {
namespace {

namespace fs = std::filesystem;
using ::testing::HasSubstr;
using ::testing::Not;

const std::string kDataDir = WXROUTE_DATA_DIR;
constexpr size_t kBigCap = size_t{1} << 30;

// A grid polar of 2 TWS x 3 TWA; `speed` is the first speed, 3 characters ("5.0").
std::string PolarText(const std::string& speed = "5.0") {
  return "TWA\\TWS;6;10\n"
         "45;" +
         speed +
         ";6.0\n"
         "90;6.5;7.5\n"
         "150;5.5;7.0\n";
}

using testing_support::ReadFile;
using testing_support::WriteTextFile;

// Prefixes the manifest's description with "EDITED " in place.
void EditDescription(const std::string& manifest_path) {
  std::string text = ReadFile(manifest_path);
  const std::string from = "\"description\": \"";
  ASSERT_NE(text.find(from), std::string::npos);
  text.replace(text.find(from), from.size(), from + "EDITED ");
  WriteTextFile(manifest_path, text);
}

class DataCacheTest : public ::testing::Test {
 protected:
  void SetUp() override { user_dir_ = root_ + "/user_polars"; }

  // A data dir of our own with a copy of the shipped gfs-2023-06-01 dataset and polars.
  std::string CopyOfDataDir() {
    const std::string dir = root_ + "/data";
    fs::create_directories(dir + "/weather");
    fs::copy(kDataDir + "/polars", dir + "/polars", fs::copy_options::recursive);
    for (const char* f : {"gfs-2023-06-01.json", "gfs_1p00_2023060112_f000.grib2"}) {
      fs::copy_file(kDataDir + "/weather/" + f, dir + "/weather/" + f);
    }
    return dir;
  }

  std::vector<std::string> FilesIn(const std::string& dir) {
    std::vector<std::string> out;
    std::error_code ec;
    for (const auto& e : fs::directory_iterator(dir, ec)) {
      out.push_back(e.path().filename().string());
    }
    std::sort(out.begin(), out.end());
    return out;
  }

  const testing_support::ScopedTempDir tmp_;
  const std::string root_ = tmp_.path();
  std::string user_dir_;
};

TEST_F(DataCacheTest, CountsPolarHitsAndMisses) {
  DataCache cache(kDataDir, user_dir_, kBigCap);
  auto a = cache.GetPolar("boeck-v2");
  ASSERT_TRUE(a.ok()) << a.status();
  EXPECT_EQ(a->id, "boeck-v2");
  EXPECT_EQ(a->polar->name(), "boeck-v2");
  EXPECT_EQ(a->sha256, *Sha256OfFile(kDataDir + "/polars/boeck-v2.csv"));
  CacheStats s = cache.Stats();
  EXPECT_EQ(s.misses, 1u);
  EXPECT_EQ(s.hits, 0u);

  auto again = cache.GetPolar("boeck-v2");
  ASSERT_TRUE(again.ok());
  EXPECT_EQ(again->polar.get(), a->polar.get());  // the same object: served from the cache
  auto other = cache.GetPolar("tongiaki");
  ASSERT_TRUE(other.ok()) << other.status();

  s = cache.Stats();
  EXPECT_EQ(s.hits, 1u);
  EXPECT_EQ(s.misses, 2u);
  EXPECT_EQ(s.evictions, 0u);
  EXPECT_EQ(s.entries, 2u);
  EXPECT_EQ(s.bytes, DataCache::PolarBytes(*a->polar) + DataCache::PolarBytes(*other->polar));
  EXPECT_EQ(cache.PolarStats().hits, 1u);
  EXPECT_EQ(cache.DatasetStats().misses, 0u);
  EXPECT_EQ(cache.DatasetStats().entries, 0u);
}

TEST_F(DataCacheTest, CountsDatasetHitsAndMisses) {
  DataCache cache(kDataDir, user_dir_, kBigCap);
  auto a = cache.GetDataset("gfs-2023-06-01");
  ASSERT_TRUE(a.ok()) << a.status();
  auto b = cache.GetDataset("gfs-2023-06-01");
  ASSERT_TRUE(b.ok()) << b.status();
  EXPECT_EQ(a->get(), b->get());
  const CacheStats s = cache.DatasetStats();
  EXPECT_EQ(s.misses, 1u);
  EXPECT_EQ(s.hits, 1u);
  EXPECT_EQ(s.entries, 1u);
  EXPECT_GE(s.bytes, (*a)->MemoryBytes());
  EXPECT_GT((*a)->MemoryBytes(), 0u);
}

TEST_F(DataCacheTest, RemembersHashesOfUnchangedFilesAndRehashesFreshOnes) {
  DataCache cache(kDataDir, user_dir_, kBigCap);
  // Shipped files are old: hashed once (manifest + one GRIB file), then trusted.
  for (int i = 0; i < 3; ++i) ASSERT_TRUE(cache.GetDataset("gfs-2023-06-01").ok());
  EXPECT_EQ(cache.DatasetStats().files_hashed, 2u);
  for (int i = 0; i < 3; ++i) ASSERT_TRUE(cache.GetPolar("boeck-v2").ok());
  EXPECT_EQ(cache.PolarStats().files_hashed, 1u);
  EXPECT_EQ(cache.Stats().hits, 4u);

  // A file changed within the last 2 s is hashed on every lookup (it may change again within
  // one timestamp tick); the lookups still hit while its content stays the same.
  ASSERT_TRUE(cache.PutPolar("fresh", PolarText()).ok());
  for (int i = 0; i < 3; ++i) ASSERT_TRUE(cache.GetPolar("fresh").ok());
  EXPECT_EQ(cache.PolarStats().files_hashed, 4u);
  EXPECT_EQ(cache.PolarStats().misses, 2u);
  EXPECT_EQ(cache.PolarStats().hits, 4u);
}

TEST_F(DataCacheTest, RefusesMalformedIdsAndNamesTheKnownOnes) {
  DataCache cache(kDataDir, user_dir_, kBigCap);
  const std::string real_file = kDataDir + "/polars/boeck-v2.csv";
  for (const std::string& id : {std::string("../polars/boeck-v2"), real_file, std::string(""),
                                std::string("a.b"), std::string(65, 'a')}) {
    EXPECT_EQ(cache.GetPolar(id).status().code(), absl::StatusCode::kInvalidArgument) << id;
    EXPECT_EQ(cache.GetDataset(id).status().code(), absl::StatusCode::kInvalidArgument) << id;
  }
  auto polar = cache.GetPolar("no-such-boat");
  EXPECT_EQ(polar.status().code(), absl::StatusCode::kNotFound);
  EXPECT_THAT(polar.status().message(), HasSubstr("boeck-v2"));
  auto dataset = cache.GetDataset("no-such-weather");
  EXPECT_EQ(dataset.status().code(), absl::StatusCode::kNotFound);
  EXPECT_THAT(dataset.status().message(), HasSubstr("tahiti-2000-07"));
  const CacheStats s = cache.Stats();
  EXPECT_EQ(s.hits + s.misses, 0u);
}

TEST_F(DataCacheTest, MemoryCapEvictsTheLeastRecentlyUsed) {
  DataCache setup(kDataDir, user_dir_, kBigCap);
  for (const char* id : {"pa", "pb", "pc"}) ASSERT_TRUE(setup.PutPolar(id, PolarText()).ok());
  const size_t one = DataCache::PolarBytes(*ParsePolarText(PolarText(), "pa.csv"));
  DataCache cache(kDataDir, user_dir_, 2 * one + one / 2);  // room for two

  auto a = cache.GetPolar("pa");
  ASSERT_TRUE(a.ok()) << a.status();
  ASSERT_EQ(DataCache::PolarBytes(*a->polar), one);
  ASSERT_TRUE(cache.GetPolar("pb").ok());
  ASSERT_TRUE(cache.GetPolar("pa").ok());  // pa is now more recent than pb
  ASSERT_TRUE(cache.GetPolar("pc").ok());  // evicts pb
  CacheStats s = cache.Stats();
  EXPECT_EQ(s.misses, 3u);
  EXPECT_EQ(s.hits, 1u);
  EXPECT_EQ(s.evictions, 1u);
  EXPECT_EQ(s.entries, 2u);
  EXPECT_EQ(s.bytes, 2 * one);

  ASSERT_TRUE(cache.GetPolar("pa").ok());  // hit
  ASSERT_TRUE(cache.GetPolar("pc").ok());  // hit; pa is now the least recent
  ASSERT_TRUE(cache.GetPolar("pb").ok());  // miss, evicts pa
  s = cache.Stats();
  EXPECT_EQ(s.hits, 3u);
  EXPECT_EQ(s.misses, 4u);
  EXPECT_EQ(s.evictions, 2u);
  ASSERT_TRUE(cache.GetPolar("pc").ok());
  EXPECT_EQ(cache.Stats().hits, 4u);
  ASSERT_TRUE(cache.GetPolar("pa").ok());
  EXPECT_EQ(cache.Stats().misses, 5u);
}

TEST_F(DataCacheTest, AnEntryLargerThanTheCapIsServedButNotKept) {
  DataCache cache(kDataDir, user_dir_, 1);
  auto a = cache.GetPolar("boeck-v2");
  ASSERT_TRUE(a.ok()) << a.status();
  EXPECT_GT(a->polar->max_speed_kn(), 0);
  auto b = cache.GetPolar("boeck-v2");
  ASSERT_TRUE(b.ok());
  const CacheStats s = cache.Stats();
  EXPECT_EQ(s.misses, 2u);
  EXPECT_EQ(s.evictions, 2u);
  EXPECT_EQ(s.entries, 0u);
  EXPECT_EQ(s.bytes, 0u);
}

TEST_F(DataCacheTest, AModifiedPolarFileIsReloaded) {
  fs::create_directories(user_dir_);
  const std::string path = user_dir_ + "/mine.csv";
  WriteTextFile(path, PolarText("5.0"));
  DataCache cache(kDataDir, user_dir_, kBigCap);
  auto first = cache.GetPolar("mine");
  ASSERT_TRUE(first.ok()) << first.status();
  EXPECT_DOUBLE_EQ(first->polar->SpeedKn(45, 6), 5.0);
  ASSERT_TRUE(cache.GetPolar("mine").ok());
  EXPECT_EQ(cache.Stats().hits, 1u);

  // Rewritten in place with the same size, at once: only the content hash tells.
  WriteTextFile(path, PolarText("5.5"));
  auto second = cache.GetPolar("mine");
  ASSERT_TRUE(second.ok()) << second.status();
  EXPECT_NE(second->sha256, first->sha256);
  EXPECT_EQ(second->sha256, *Sha256OfFile(path));
  EXPECT_DOUBLE_EQ(second->polar->SpeedKn(45, 6), 5.5);
  EXPECT_DOUBLE_EQ(first->polar->SpeedKn(45, 6), 5.0);  // a holder keeps what it had

  // A different size.
  WriteTextFile(path, PolarText("4.25"));
  auto third = cache.GetPolar("mine");
  ASSERT_TRUE(third.ok()) << third.status();
  EXPECT_DOUBLE_EQ(third->polar->SpeedKn(45, 6), 4.25);
  EXPECT_NE(third->sha256, second->sha256);

  const CacheStats s = cache.Stats();
  EXPECT_EQ(s.misses, 3u);
  EXPECT_EQ(s.entries, 1u);  // the stale versions were replaced, not kept
  EXPECT_EQ(s.evictions, 0u);

  // Unchanged from now on: a hit.
  auto fourth = cache.GetPolar("mine");
  ASSERT_TRUE(fourth.ok());
  EXPECT_EQ(fourth->polar.get(), third->polar.get());
}

TEST_F(DataCacheTest, AModifiedDatasetManifestIsReloaded) {
  const std::string data = CopyOfDataDir();
  DataCache cache(data, user_dir_, kBigCap);
  auto first = cache.GetDataset("gfs-2023-06-01");
  ASSERT_TRUE(first.ok()) << first.status();
  const std::string manifest_path = data + "/weather/gfs-2023-06-01.json";
  ASSERT_NO_FATAL_FAILURE(EditDescription(manifest_path));

  auto second = cache.GetDataset("gfs-2023-06-01");
  ASSERT_TRUE(second.ok()) << second.status();
  EXPECT_NE(second->get(), first->get());
  EXPECT_THAT((*second)->manifest().description, HasSubstr("EDITED "));
  EXPECT_THAT((*first)->manifest().description, Not(HasSubstr("EDITED ")));
  const CacheStats s = cache.DatasetStats();
  EXPECT_EQ(s.misses, 2u);
  EXPECT_EQ(s.entries, 1u);
}

// Until every file in `paths` is older than the cache's 2 s racy window (by mtime and
// ctime), so that the cache may trust their signatures.
void WaitUntilQuiet(const std::vector<std::string>& paths) {
  for (;;) {
    int64_t newest = 0;
    for (const std::string& p : paths) {
      struct stat st {};
      ASSERT_EQ(::stat(p.c_str(), &st), 0) << p;
      newest = std::max({newest, int64_t(st.st_mtim.tv_sec) * 1'000'000'000 + st.st_mtim.tv_nsec,
                         int64_t(st.st_ctim.tv_sec) * 1'000'000'000 + st.st_ctim.tv_nsec});
    }
    timespec now{};
    ::clock_gettime(CLOCK_REALTIME, &now);
    const int64_t now_ns = int64_t(now.tv_sec) * 1'000'000'000 + now.tv_nsec;
    if (now_ns - newest > 2'100'000'000) return;
    std::this_thread::sleep_for(std::chrono::milliseconds(100));
  }
}

TEST_F(DataCacheTest, AQuickCheckStatsTheDatasetsFilesAndAFullScanFollowsAtTheInterval) {
  DataCache cache(kDataDir, user_dir_, kBigCap);
  cache.set_dataset_rescan_ms(3'600'000);
  // Shipped files are old: one listing of weather/, then only the dataset's own files.
  for (int i = 0; i < 3; ++i) ASSERT_TRUE(cache.GetDataset("gfs-2023-06-01").ok());
  EXPECT_EQ(cache.DatasetStats().scans, 1u);
  EXPECT_EQ(cache.DatasetStats().hits, 2u);
  // Another id has its own full lookup; an unknown id always lists the folder.
  ASSERT_TRUE(cache.GetDataset("tahiti-2000-07").ok());
  EXPECT_EQ(cache.DatasetStats().scans, 2u);
  EXPECT_FALSE(cache.GetDataset("no-such-set").ok());
  EXPECT_FALSE(cache.GetDataset("no-such-set").ok());
  EXPECT_EQ(cache.DatasetStats().scans, 4u);
  // Interval 0: every lookup scans (and still hits).
  cache.set_dataset_rescan_ms(0);
  for (int i = 0; i < 2; ++i) ASSERT_TRUE(cache.GetDataset("gfs-2023-06-01").ok());
  EXPECT_EQ(cache.DatasetStats().scans, 6u);
  EXPECT_EQ(cache.DatasetStats().hits, 4u);
}

TEST_F(DataCacheTest, AnEditedOrReplacedDatasetFileIsSeenPastTheQuickCheck) {
  const std::string data = CopyOfDataDir();
  const std::string manifest_path = data + "/weather/gfs-2023-06-01.json";
  const std::string grib_path = data + "/weather/gfs_1p00_2023060112_f000.grib2";
  ASSERT_NO_FATAL_FAILURE(WaitUntilQuiet({data + "/weather", manifest_path, grib_path}));
  DataCache cache(data, user_dir_, kBigCap);
  cache.set_dataset_rescan_ms(3'600'000);  // only the quick check between these lookups
  auto first = cache.GetDataset("gfs-2023-06-01");
  ASSERT_TRUE(first.ok()) << first.status();
  auto again = cache.GetDataset("gfs-2023-06-01");
  ASSERT_TRUE(again.ok()) << again.status();
  EXPECT_EQ(again->get(), first->get());
  EXPECT_EQ(cache.DatasetStats().scans, 1u);  // the second lookup stat'ed the files only

  // The data file edited in place (one byte appended): noticed, and the loader refuses it (its
  // checksum no longer matches the manifest's) rather than the old version being served.
  const std::string grib = ReadFile(grib_path);
  WriteTextFile(grib_path, grib + "x");
  auto edited = cache.GetDataset("gfs-2023-06-01");
  ASSERT_FALSE(edited.ok());
  EXPECT_THAT(std::string(edited.status().message()), HasSubstr("gfs_1p00_2023060112_f000"));
  EXPECT_EQ(cache.DatasetStats().scans, 2u);

  // Replaced by a file of the original content (a rename over it): the same content key, so
  // the cached version is served again.
  WriteTextFile(grib_path + ".new", grib);
  fs::rename(grib_path + ".new", grib_path);
  auto restored = cache.GetDataset("gfs-2023-06-01");
  ASSERT_TRUE(restored.ok()) << restored.status();
  EXPECT_EQ(restored->get(), first->get());
  EXPECT_EQ(cache.DatasetStats().scans, 3u);

  // The manifest edited once the files are quiet again (a remembered quick check): the new
  // version is loaded.
  ASSERT_NO_FATAL_FAILURE(WaitUntilQuiet({data + "/weather", manifest_path, grib_path}));
  ASSERT_TRUE(cache.GetDataset("gfs-2023-06-01").ok());
  auto quick = cache.GetDataset("gfs-2023-06-01");
  ASSERT_TRUE(quick.ok());
  EXPECT_EQ(cache.DatasetStats().scans, 4u);  // the quick check is in use again
  ASSERT_NO_FATAL_FAILURE(EditDescription(manifest_path));
  auto second = cache.GetDataset("gfs-2023-06-01");
  ASSERT_TRUE(second.ok()) << second.status();
  EXPECT_NE(second->get(), first->get());
  EXPECT_THAT((*second)->manifest().description, HasSubstr("EDITED "));
  EXPECT_EQ(cache.DatasetStats().scans, 5u);
}

TEST_F(DataCacheTest, PutPolarStoresAValidPolarAtomically) {
  DataCache cache(kDataDir, user_dir_, kBigCap);
  ASSERT_TRUE(cache.PutPolar("my-boat_2", PolarText()).ok());
  EXPECT_EQ(FilesIn(user_dir_), (std::vector<std::string>{"my-boat_2.csv"}));  // no temp left
  EXPECT_EQ(ReadFile(user_dir_ + "/my-boat_2.csv"), PolarText());
  auto p = cache.GetPolar("my-boat_2");
  ASSERT_TRUE(p.ok()) << p.status();
  EXPECT_EQ(p->polar->name(), "my-boat_2");
  EXPECT_DOUBLE_EQ(p->polar->SpeedKn(90, 10), 7.5);

  // Replacing the user's own polar is allowed and served at once.
  ASSERT_TRUE(cache.PutPolar("my-boat_2", PolarText("4.5")).ok());
  auto q = cache.GetPolar("my-boat_2");
  ASSERT_TRUE(q.ok()) << q.status();
  EXPECT_NE(q->sha256, p->sha256);
  EXPECT_DOUBLE_EQ(q->polar->SpeedKn(45, 6), 4.5);
  EXPECT_EQ(FilesIn(user_dir_), (std::vector<std::string>{"my-boat_2.csv"}));
}

TEST_F(DataCacheTest, PutPolarListsEveryDefect) {
  DataCache cache(kDataDir, user_dir_, kBigCap);
  const std::string bad =
      "TWA\\TWS;6;10\n"
      "45;5.0;abc\n"
      "90;6.5\n"
      "150;5.5;-7.0\n";
  const PolarLintReport report = LintPolarText(bad, "bad.csv");
  ASSERT_GE(report.defects.size(), 3u);
  const Status s = cache.PutPolar("bad", bad);
  EXPECT_EQ(s.code(), absl::StatusCode::kInvalidArgument);
  for (const PolarDefect& d : report.defects) {
    EXPECT_THAT(s.message(), HasSubstr(absl::StrCat("\n", d.line, ":", d.column, ": ", d.message)));
  }
  EXPECT_THAT(s.message(), HasSubstr(absl::StrCat(report.defects.size(), " defects")));
  EXPECT_THAT(s.message(), Not(HasSubstr("bad.csv:")));  // positions only, no file name
  EXPECT_TRUE(FilesIn(user_dir_).empty());
  EXPECT_EQ(cache.GetPolar("bad").status().code(), absl::StatusCode::kNotFound);
}

TEST_F(DataCacheTest, PutPolarRefusesOversizedTexts) {
  DataCache cache(kDataDir, user_dir_, kBigCap);
  std::string big = PolarText();
  big += std::string(DataCache::kDefaultMaxPolarBytes - big.size() + 1, '\n');
  ASSERT_EQ(big.size(), 256u * 1024 + 1);
  const Status s = cache.PutPolar("big", big);
  EXPECT_EQ(s.code(), absl::StatusCode::kInvalidArgument);
  EXPECT_THAT(s.message(), HasSubstr("262144"));
  // At the limit it is fine (blank lines are allowed).
  big.pop_back();
  EXPECT_TRUE(cache.PutPolar("big", big).ok());

  DataCache small(kDataDir, user_dir_, kBigCap, /*max_polar_bytes=*/32);
  EXPECT_EQ(small.PutPolar("small", PolarText()).code(), absl::StatusCode::kInvalidArgument);
}

TEST_F(DataCacheTest, PutPolarRefusesShippedAndMalformedIds) {
  DataCache cache(kDataDir, user_dir_, kBigCap);
  const Status shipped = cache.PutPolar("boeck-v2", PolarText());
  EXPECT_EQ(shipped.code(), absl::StatusCode::kFailedPrecondition);
  EXPECT_THAT(shipped.message(), HasSubstr("shipped"));
  for (const std::string& id :
       {std::string(""), std::string("../evil"), std::string("a/b"), std::string("a.csv"),
        std::string("with space"), std::string(65, 'x')}) {
    EXPECT_EQ(cache.PutPolar(id, PolarText()).code(), absl::StatusCode::kInvalidArgument) << id;
  }
  EXPECT_TRUE(cache.PutPolar(std::string(64, 'x'), PolarText()).ok());
  EXPECT_EQ(FilesIn(user_dir_), (std::vector<std::string>{std::string(64, 'x') + ".csv"}));
  EXPECT_TRUE(fs::exists(kDataDir + "/polars/boeck-v2.csv"));

  DataCache no_user_dir(kDataDir, "", kBigCap);
  EXPECT_EQ(no_user_dir.PutPolar("fine", PolarText()).code(),
            absl::StatusCode::kFailedPrecondition);
}

TEST_F(DataCacheTest, ListsShippedAndUserPolarsAndDatasets) {
  DataCache cache(kDataDir, user_dir_, kBigCap);
  ASSERT_TRUE(cache.PutPolar("zz-user", PolarText()).ok());
  // A user file with a shipped id is hidden by the shipped polar.
  WriteTextFile(user_dir_ + "/tongiaki.csv", PolarText("1.0"));
  std::vector<std::string> ids;
  for (const PolarInfo& p : cache.ListPolars()) {
    ids.push_back(p.id + (p.shipped ? "" : "*"));
  }
  EXPECT_EQ(ids, (std::vector<std::string>{"boeck-v2", "first40-farr", "first40-orgi", "tongiaki",
                                           "zz-user*"}));
  auto t = cache.GetPolar("tongiaki");
  ASSERT_TRUE(t.ok());
  EXPECT_EQ(t->sha256, *Sha256OfFile(kDataDir + "/polars/tongiaki.csv"));

  const std::vector<DatasetInfo> datasets = cache.ListDatasets();
  ASSERT_EQ(datasets.size(), 3u);
  EXPECT_EQ(datasets[0].id, "gfs-2017-09-06-caribbean");
  EXPECT_EQ(datasets[1].id, "gfs-2023-06-01");
  EXPECT_EQ(datasets[2].id, "tahiti-2000-07");
  EXPECT_EQ(datasets[2].files.size(), 2u);
  EXPECT_THAT(datasets[2].attribution, HasSubstr("ERA-Interim"));
  EXPECT_EQ(cache.Stats().misses, 1u);  // listing loads nothing
}

TEST_F(DataCacheTest, ABrokenManifestIsLeftOutOfTheListing) {
  const std::string data = CopyOfDataDir();
  WriteTextFile(data + "/weather/broken.json", "{ not json");
  DataCache cache(data, user_dir_, kBigCap);
  const std::vector<DatasetInfo> datasets = cache.ListDatasets();
  ASSERT_EQ(datasets.size(), 1u);
  EXPECT_EQ(datasets[0].id, "gfs-2023-06-01");
  EXPECT_TRUE(cache.GetDataset("gfs-2023-06-01").ok());
}

TEST_F(DataCacheTest, ConcurrentFirstRequestsForADatasetLoadItOnce) {
  constexpr int kThreads = 8;
  DataCache cache(kDataDir, user_dir_, kBigCap);
  std::latch start(kThreads);
  std::vector<std::shared_ptr<const Dataset>> got(kThreads);
  std::vector<std::string> errors(kThreads);
  std::vector<std::thread> threads;
  for (int i = 0; i < kThreads; ++i) {
    threads.emplace_back([&, i] {
      start.arrive_and_wait();
      auto d = cache.GetDataset("tahiti-2000-07");
      if (d.ok()) {
        got[i] = *d;
      } else {
        errors[i] = d.status().ToString();
      }
    });
  }
  for (std::thread& t : threads) t.join();
  for (int i = 0; i < kThreads; ++i) {
    ASSERT_TRUE(errors[i].empty()) << errors[i];
    EXPECT_EQ(got[i].get(), got[0].get()) << i;
  }
  const CacheStats s = cache.DatasetStats();
  EXPECT_EQ(s.misses, 1u);  // one load
  EXPECT_EQ(s.hits, static_cast<uint64_t>(kThreads - 1));
  EXPECT_EQ(s.entries, 1u);
}

TEST_F(DataCacheTest, ConcurrentFirstRequestsForAPolarLoadItOnce) {
  constexpr int kThreads = 8;
  DataCache cache(kDataDir, user_dir_, kBigCap);
  std::latch start(kThreads);
  std::vector<const Polar*> got(kThreads, nullptr);
  std::vector<std::thread> threads;
  for (int i = 0; i < kThreads; ++i) {
    threads.emplace_back([&, i] {
      start.arrive_and_wait();
      auto p = cache.GetPolar("first40-orgi");
      if (p.ok()) got[i] = p->polar.get();
    });
  }
  for (std::thread& t : threads) t.join();
  ASSERT_NE(got[0], nullptr);
  for (int i = 0; i < kThreads; ++i) EXPECT_EQ(got[i], got[0]) << i;
  EXPECT_EQ(cache.PolarStats().misses, 1u);
  EXPECT_EQ(cache.PolarStats().hits, static_cast<uint64_t>(kThreads - 1));
}

}  // namespace
}  // namespace wxroute::server
