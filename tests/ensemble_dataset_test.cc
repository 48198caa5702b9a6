// Ensemble datasets (core/weather/dataset.h, docs/ensembles.md "Ensemble datasets"): the
// manifest's "members", a GRIB file whose messages carry member numbers, per-member files, and
// the refusals. The values compared with are ecCodes' grib_get readings of the files
// (tests/data/weather/ensemble/README.md).
#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <string>

#include "absl/strings/str_cat.h"
#include "core/common/time_utc.h"
#include "core/weather/dataset.h"
#include "core/weather/grib_reader.h"
#include "tests/temp_dir.h"

namespace wxroute {
namespace {

namespace fs = std::filesystem;
using ::testing::HasSubstr;

const std::string kEns3 =
    std::string(WXROUTE_TEST_DATA_DIR) + "/weather/ensemble/gfs_ens3_caribbean.grib2";
const std::string kGfs =
    std::string(WXROUTE_DATA_DIR) + "/weather/gfs_1p00_2017090618_f000-f144_caribbean.grib2";
constexpr char kHead[] = R"("id": "e", "description": "d", "licence": "l")";

// u and v at 25 N 75 W, 2017-09-07T06Z (a grid point and a time step).
void ExpectWindAt(const WeatherSource& w, double u, double v) {
  WeatherSample s;
  const double t = ParseUtcHours("2017-09-07T06:00Z").value();
  ASSERT_TRUE(w.Sample(25, -75, t, TimeInterpolation::kLinear, {false, false}, &s));
  EXPECT_NEAR(s.wind_u_mps, u, 1e-5);
  EXPECT_NEAR(s.wind_v_mps, v, 1e-5);
}

class EnsembleDatasetTest : public ::testing::Test {
 protected:
  // A manifest `json` next to copies of the two GRIB files, loaded.
  StatusOr<std::shared_ptr<const Dataset>> Load(const std::string& json) {
    fs::copy_file(kEns3, dir_ / "ens3.grib2", fs::copy_options::overwrite_existing);
    fs::copy_file(kGfs, dir_ / "gfs.grib2", fs::copy_options::overwrite_existing);
    std::ofstream(dir_ / "m.json") << json;
    return Dataset::FromManifest((dir_ / "m.json").string());
  }
  const testing_support::ScopedTempDir tmp_;
  const fs::path dir_{tmp_.path()};
};

TEST(EnsembleManifest, MembersAreParsedSortedWithDefaultLabels) {
  auto m = ParseDatasetManifest(std::string("{") + kHead + R"(, "members": [
      {"number": 3, "files": [{"path": "c.grib2"}]},
      {"number": 0, "files": [{"path": "a.grib2"}, {"path": "w.nc"}]},
      {"number": 1, "label": "warm", "files": [{"path": "b.grib2"}]}]})",
                                "t");
  ASSERT_TRUE(m.ok()) << m.status();
  EXPECT_TRUE(m->files.empty());
  ASSERT_EQ(m->members.size(), 3u);
  EXPECT_EQ(m->members[0].number, 0);
  EXPECT_EQ(m->members[0].label, "control");
  EXPECT_EQ(m->members[0].files.size(), 2u);
  EXPECT_EQ(m->members[1].label, "warm");
  EXPECT_EQ(m->members[2].label, "member 3");
  EXPECT_EQ(m->members[2].files[0].path, "c.grib2");
}

TEST(EnsembleManifest, BadMembersAreRefusedNamingTheProblem) {
  const std::string head = std::string("{") + kHead + ", ";
  struct Case {
    std::string json, message;
  };
  for (const Case& c : {
           Case{R"("members": [])", "\"members\" must be an array of 1 to 200"},
           Case{R"("members": {"number": 0})", "\"members\" must be an array"},
           Case{R"("members": [{"label": "x"}])", "a whole \"number\""},
           Case{R"("members": [{"number": 1.5}])", "a whole \"number\""},
           Case{R"("members": [{"number": 1000, "files": [{"path": "a"}]}])",
                "member number 1000 is not allowed; use 0 to 999"},
           Case{R"("members": [{"number": 2, "files": [{"path": "a"}]},
                               {"number": 2, "files": [{"path": "b"}]}])",
                "member number 2 appears twice"},
           Case{R"("members": [{"number": 4}])",
                "member 4 has no files and there are no shared \"files\""},
           Case{R"("members": [{"number": 0, "files": [{"path": "../x.grib2"}]}])",
                "would leave the manifest's folder"},
           Case{R"("members": [{"number": 0, "files": "a.grib2"}])",
                "member 0's \"files\" must be an array"},
           Case{R"("members": [{"number": 0, "label": 7, "files": [{"path": "a"}]}])",
                "\"label\" must be a string"},
       }) {
    auto m = ParseDatasetManifest(head + c.json + "}", "t");
    ASSERT_FALSE(m.ok()) << c.json;
    EXPECT_EQ(m.status().code(), absl::StatusCode::kInvalidArgument);
    EXPECT_THAT(m.status().message(), HasSubstr(c.message)) << c.json;
  }
  std::string many = head + R"("files": [{"path": "a"}], "members": [)";
  for (int i = 0; i <= kMaxDatasetMembers; ++i) {
    if (i > 0) many += ",";
    absl::StrAppend(&many, R"({"number": )", i, "}");
  }
  EXPECT_THAT(ParseDatasetManifest(many + "]}", "t").status().message(),
              HasSubstr("1 to 200 objects"));
}

TEST_F(EnsembleDatasetTest, AMemberKeyedGribFileMakesOneMemberPerNumber) {
  auto d = Load(std::string("{") + kHead + R"(, "files": [{"path": "ens3.grib2"}]})");
  ASSERT_TRUE(d.ok()) << d.status();
  const auto& members = (*d)->members();
  ASSERT_EQ(members.size(), 3u);
  EXPECT_EQ(members[0].label, "control");
  EXPECT_EQ(members[2].label, "member 2");
  ExpectWindAt(*members[0].weather, -5.21883, 1.93457);
  ExpectWindAt(*members[1].weather, -5.73771, 2.12902);
  ExpectWindAt(*members[2].weather, -4.69994, 1.74011);
  // The dataset's own weather is the control's; one file, hashed once.
  ExpectWindAt(*(*d)->weather(), -5.21883, 1.93457);
  EXPECT_EQ((*d)->files().size(), 1u);
  ASSERT_EQ((*d)->Summaries().size(), 1u);
  EXPECT_EQ((*d)->Summaries()[0].steps, 9u);
  // Given as a file, without a manifest, too.
  auto f = Dataset::FromFiles({(dir_ / "ens3.grib2").string()});
  ASSERT_TRUE(f.ok()) << f.status();
  EXPECT_EQ((*f)->members().size(), 3u);
}

TEST_F(EnsembleDatasetTest, PerMemberFilesAndMembersChosenFromAKeyedFile) {
  // Member 0 from the keyed file (its control's messages), member 5 from the deterministic
  // forecast, member 2 from the keyed file's member 2.
  auto d = Load(std::string("{") + kHead + R"(, "members": [
      {"number": 5, "label": "the forecast", "files": [{"path": "gfs.grib2"}]},
      {"number": 0, "files": [{"path": "ens3.grib2"}]},
      {"number": 2, "files": [{"path": "ens3.grib2"}]}]})");
  ASSERT_TRUE(d.ok()) << d.status();
  const auto& members = (*d)->members();
  ASSERT_EQ(members.size(), 3u);
  EXPECT_EQ(members[0].number, 0);
  EXPECT_EQ(members[1].number, 2);
  EXPECT_EQ(members[2].number, 5);
  EXPECT_EQ(members[2].label, "the forecast");
  ExpectWindAt(*members[0].weather, -5.21883, 1.93457);
  ExpectWindAt(*members[1].weather, -4.69994, 1.74011);
  ExpectWindAt(*members[2].weather, -5.21883, 1.93457);  // the control is the forecast
  EXPECT_EQ((*d)->files().size(), 2u);
}

TEST_F(EnsembleDatasetTest, AMemberTheFilesLackIsRefused) {
  auto d =
      Load(std::string("{") + kHead +
           R"(, "files": [{"path": "ens3.grib2"}], "members": [{"number": 0}, {"number": 4}]})");
  ASSERT_FALSE(d.ok());
  EXPECT_THAT(d.status().message(), HasSubstr("member 4"));
}

TEST_F(EnsembleDatasetTest, AWrongHashIsRefused) {
  auto d = Load(std::string("{") + kHead + R"(, "members": [{"number": 0, "files": [{"path":
      "gfs.grib2", "sha256": "0000000000000000000000000000000000000000000000000000000000000000"}]}]})");
  ASSERT_FALSE(d.ok());
  EXPECT_THAT(d.status().message(), HasSubstr("but the manifest says"));
}

// Every member from one pass over the file (what Dataset reads) equals a read of that member.
TEST(GribMembers, OnePassGivesWhatAReadPerMemberGives) {
  auto parts = ReadGribMembers(kEns3);
  ASSERT_TRUE(parts.ok()) << parts.status();
  ASSERT_EQ(parts->size(), 3u);
  for (int n = 0; n < 3; ++n) {
    const GribMember& part = (*parts)[size_t(n)];
    ASSERT_EQ(part.number, n);
    GribReadOptions options;
    options.member = n;
    auto alone = ReadGribFile(kEns3, options);
    ASSERT_TRUE(alone.ok()) << alone.status();
    ASSERT_TRUE(part.contents.fields.wind && alone->fields.wind);
    const GriddedField& a = *part.contents.fields.wind;
    const GriddedField& b = *alone->fields.wind;
    EXPECT_EQ(a.times_hours(), b.times_hours());
    ASSERT_EQ(a.grid().nlat, b.grid().nlat);
    ASSERT_EQ(a.grid().nlon, b.grid().nlon);
    for (size_t t = 0; t < a.times_hours().size(); ++t)
      for (int c = 0; c < 2; ++c)
        for (int r = 0; r < a.grid().nlat; ++r)
          for (int k = 0; k < a.grid().nlon; ++k)
            ASSERT_EQ(a.value(t, c, r, k), b.value(t, c, r, k));
    EXPECT_EQ(part.contents.notes, alone->notes);
    EXPECT_EQ(part.contents.format, "grib2");
  }
  // The members differ (the values compared with in the tests above).
  EXPECT_NE((*parts)[0].contents.fields.wind->value(1, 0, 5, 5),
            (*parts)[1].contents.fields.wind->value(1, 0, 5, 5));
  // A deterministic file: one part without a number, as ReadGribFile reads it.
  auto one = ReadGribMembers(kGfs);
  ASSERT_TRUE(one.ok()) << one.status();
  ASSERT_EQ(one->size(), 1u);
  EXPECT_FALSE(one->front().number.has_value());
  auto whole = ReadGribFile(kGfs);
  ASSERT_TRUE(whole.ok()) << whole.status();
  EXPECT_EQ(one->front().contents.fields.wind->times_hours(), whole->fields.wind->times_hours());
  EXPECT_EQ(one->front().contents.notes, whole->notes);
  // Errors as ReadGribFile's.
  EXPECT_EQ(ReadGribMembers("/nonexistent/x.grib2").status().code(),
            ReadGribFile("/nonexistent/x.grib2").status().code());
}

}  // namespace
}  // namespace wxroute
