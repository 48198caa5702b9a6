// Dataset manifests, provenance hashes, multi-file datasets and the shipped datasets.
#include "core/weather/dataset.h"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>

#include "core/common/time_utc.h"
#include "core/polar/polar_catalog.h"
#include "tests/temp_dir.h"

namespace wxroute {
namespace {

namespace fs = std::filesystem;
const std::string kData = WXROUTE_DATA_DIR;

std::string Manifest(const std::string& files) {
  return R"({"id": "t1", "description": "d", "licence": "l", "files": )" + files + "}";
}

TEST(Manifest, ParsesAndValidates) {
  auto m = ParseDatasetManifest(
      Manifest(
          R"([{"path": "a.nc", "sha256": "ABCDEF0123456789abcdef0123456789ABCDEF0123456789abcdef0123456789"}])"),
      "m.json");
  ASSERT_TRUE(m.ok()) << m.status();
  EXPECT_EQ(m->id, "t1");
  ASSERT_EQ(m->files.size(), 1u);
  EXPECT_EQ(m->files[0].sha256, "abcdef0123456789abcdef0123456789abcdef0123456789abcdef0123456789");
  struct Case {
    std::string text, message;
  };
  const Case bad[] = {
      {"{", "not valid JSON"},
      {"[]", "must be a JSON object"},
      {R"({"description": "d", "licence": "l", "files": [{"path": "a"}]})", "\"id\" is missing"},
      {R"({"id": "a/b", "description": "d", "licence": "l", "files": [{"path": "a"}]})",
       "not allowed"},
      {R"({"id": 3, "description": "d", "licence": "l", "files": [{"path": "a"}]})",
       "must be a string"},
      {Manifest("[]"), "non-empty array"},
      {Manifest(R"([{"path": "../outside.nc"}])"), "would leave the manifest's folder"},
      {Manifest(R"([{"path": "/etc/passwd"}])"), "would leave the manifest's folder"},
      {Manifest(R"([{"path": "a/../../b.nc"}])"), "would leave the manifest's folder"},
      {Manifest(R"([{"path": "a.nc", "sha256": "xyz"}])"), "64 hex digits"},
      {Manifest(R"([3])"), "must be an object"},
  };
  for (const Case& c : bad) {
    auto r = ParseDatasetManifest(c.text, "m.json");
    EXPECT_FALSE(r.ok()) << c.text;
    EXPECT_THAT(r.status().message(), testing::HasSubstr(c.message)) << c.text;
  }
}

TEST(Sha256, KnownDigest) {
  // sha256sum of the three bytes "abc" (FIPS 180-2 example).
  const wxroute::testing_support::ScopedTempDir tmp;
  const std::string path = tmp.File("abc.txt");
  std::ofstream(path, std::ios::binary) << "abc";
  EXPECT_EQ(*Sha256OfFile(path),
            "ba7816bf8f01cfea414140de5dae2223b00361a396177a9cb410ff61f20015ad");
}

TEST(ShippedDatasets, TahitiJuly2000) {
  auto d = LoadDataset("tahiti-2000-07", kData);
  ASSERT_TRUE(d.ok()) << d.status();
  const auto summaries = (*d)->Summaries();
  ASSERT_EQ(summaries.size(), 2u);
  EXPECT_EQ(summaries[0].kind, "wind");
  EXPECT_EQ(summaries[0].steps, 56u);
  EXPECT_EQ(summaries[0].step_hours, 6.0);
  EXPECT_EQ(summaries[0].begin_hours, *ParseUtcHours("2000-07-01T00:00Z"));
  EXPECT_EQ(summaries[0].end_hours, *ParseUtcHours("2000-07-14T18:00Z"));
  EXPECT_EQ(summaries[1].kind, "waves");
  EXPECT_EQ(summaries[1].steps, 124u);
  ASSERT_EQ((*d)->files().size(), 2u);
  // sha256sum of the shipped files.
  EXPECT_EQ((*d)->files()[0].sha256,
            "4b7509cd03515500e56353d68f50907631f226d64e2089c180c64e02049505bf");
  EXPECT_TRUE((*d)->weather()->has_waves());
  EXPECT_FALSE((*d)->weather()->has_currents());
  WeatherSample s;
  EXPECT_TRUE((*d)->weather()->Sample(-15, -145, *ParseUtcHours("2000-07-03T03:00Z"),
                                      TimeInterpolation::kLinear, {}, &s));
  EXPECT_FALSE((*d)->weather()->Sample(-15, -145, *ParseUtcHours("2000-07-15T00:00Z"),
                                       TimeInterpolation::kLinear, {}, &s));
}

TEST(ShippedDatasets, GfsSingleTime) {
  auto d = LoadDataset("gfs-2023-06-01", kData);
  ASSERT_TRUE(d.ok()) << d.status();
  const auto summaries = (*d)->Summaries();
  ASSERT_EQ(summaries.size(), 1u);
  EXPECT_EQ(summaries[0].steps, 1u);
  EXPECT_TRUE(summaries[0].grid.IsGlobal());
  EXPECT_EQ(summaries[0].begin_hours, *ParseUtcHours("2023-06-01T12:00Z"));
}

TEST(Datasets, ListAndUnknownIds) {
  auto list = ListDatasetManifests(kData);
  ASSERT_TRUE(list.ok()) << list.status();
  ASSERT_EQ(list->size(), 3u);
  EXPECT_EQ((*list)[0].first.id, "gfs-2017-09-06-caribbean");
  EXPECT_EQ((*list)[1].first.id, "gfs-2023-06-01");
  EXPECT_EQ((*list)[2].first.id, "tahiti-2000-07");
  auto unknown = LoadDataset("atlantis-1999", kData);
  EXPECT_EQ(unknown.status().code(), absl::StatusCode::kNotFound);
  EXPECT_THAT(unknown.status().message(), testing::HasSubstr("tahiti-2000-07"));
}

class TempDir : public testing::Test {
 protected:
  std::string Write(const std::string& name, const std::string& text) {
    const fs::path p = dir_ / name;
    std::ofstream(p, std::ios::binary) << text;
    return p.string();
  }
  const wxroute::testing_support::ScopedTempDir tmp_;
  const fs::path dir_{tmp_.path()};
};

TEST_F(TempDir, ShaMismatchIsRefused) {
  fs::copy_file(kData + "/weather/gfs_1p00_2023060112_f000.grib2", dir_ / "gfs.grib2");
  const std::string m = Write("m.json", Manifest(R"([{"path": "gfs.grib2", "sha256": ")" +
                                                 std::string(64, '0') + R"("}])"));
  auto d = Dataset::FromManifest(m);
  EXPECT_FALSE(d.ok());
  EXPECT_THAT(d.status().message(), testing::HasSubstr("has SHA-256"));
}

TEST_F(TempDir, LinksOutOfTheFolderAreRefused) {
  fs::create_symlink(kData + "/weather/gfs_1p00_2023060112_f000.grib2", dir_ / "link.grib2");
  auto d = Dataset::FromManifest(Write("m.json", Manifest(R"([{"path": "link.grib2"}])")));
  EXPECT_FALSE(d.ok());
  EXPECT_THAT(d.status().message(), testing::HasSubstr("outside the manifest's folder"));
}

TEST_F(TempDir, MissingEmptyAndForeignFiles) {
  EXPECT_EQ(Dataset::FromManifest((dir_ / "none.json").string()).status().code(),
            absl::StatusCode::kNotFound);
  auto missing = Dataset::FromManifest(Write("m.json", Manifest(R"([{"path": "nope.nc"}])")));
  EXPECT_THAT(missing.status().message(), testing::HasSubstr("nope.nc"));
  Write("empty.nc", "");
  EXPECT_THAT(ReadWeatherFile((dir_ / "empty.nc").string()).status().message(),
              testing::HasSubstr("is empty"));
  Write("text.grib", "hello, not weather");
  EXPECT_THAT(ReadWeatherFile((dir_ / "text.grib").string()).status().message(),
              testing::HasSubstr("neither GRIB"));
}

TEST_F(TempDir, TwoFilesOfTheSameTimeAreADuplicate) {
  const std::string gfs = kData + "/weather/gfs_1p00_2023060112_f000.grib2";
  fs::copy_file(gfs, dir_ / "copy.grib2");
  auto d = Dataset::FromFiles({gfs, (dir_ / "copy.grib2").string()});
  EXPECT_FALSE(d.ok());
  EXPECT_THAT(d.status().message(), testing::HasSubstr("cannot be joined"));
}

TEST(MergeAlongTime, JoinsInTimeOrder) {
  LatLonGrid g{0, 1, 2, 0, 1, 2};
  auto a = *GriddedField::Create("a", g, {6.0, 12.0}, 1, std::vector<float>(8, 1.0f));
  auto b = *GriddedField::Create("b", g, {0.0, 18.0}, 1, std::vector<float>(8, 2.0f));
  auto m = MergeAlongTime(a, b);
  ASSERT_TRUE(m.ok()) << m.status();
  EXPECT_EQ(m->times_hours(), (std::vector<double>{0, 6, 12, 18}));
  EXPECT_EQ(m->value(0, 0, 0, 0), 2.0f);
  EXPECT_EQ(m->value(1, 0, 0, 0), 1.0f);
  EXPECT_EQ(m->value(3, 0, 1, 1), 2.0f);
  LatLonGrid other{0, 2, 2, 0, 1, 2};
  auto c = *GriddedField::Create("c", other, {24.0}, 1, std::vector<float>(4, 0.0f));
  EXPECT_FALSE(MergeAlongTime(a, c).ok());
}

TEST(PolarCatalog, IdsAndFiles) {
  const auto polars = ListPolars(kData);
  std::vector<std::string> ids;
  for (const auto& p : polars) ids.push_back(p.id);
  EXPECT_EQ(ids,
            (std::vector<std::string>{"boeck-v2", "first40-farr", "first40-orgi", "tongiaki"}));
  auto tongiaki = LoadPolar("tongiaki", kData);
  ASSERT_TRUE(tongiaki.ok()) << tongiaki.status();
  EXPECT_EQ(tongiaki->twa_deg().size(), 8u);
  EXPECT_EQ(tongiaki->tws_kn().size(), 12u);
  EXPECT_TRUE(LoadPolar(kData + "/polars/first40-orgi.csv", kData).ok());
  auto unknown = LoadPolar("catamaran", kData);
  EXPECT_EQ(unknown.status().code(), absl::StatusCode::kNotFound);
  EXPECT_THAT(unknown.status().message(), testing::HasSubstr("boeck-v2, first40-farr"));
}

}  // namespace
}  // namespace wxroute
