// Ensemble members in GRIB files (core/weather/grib_reader.h, GribReadOptions::member): the
// members a file holds, one member read on request, several refused when none is chosen. The
// files and the values compared with (read by ecCodes' grib_get, not by wxroute) are described
// in tests/data/weather/ensemble/README.md.
#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <string>
#include <vector>

#include "core/common/time_utc.h"
#include "core/weather/grib_reader.h"

namespace wxroute {
namespace {

using ::testing::ElementsAre;
using ::testing::HasSubstr;

const std::string kDir = std::string(WXROUTE_TEST_DATA_DIR) + "/weather/ensemble/";
const std::string kEns3 = kDir + "gfs_ens3_caribbean.grib2";
const std::string kEns50 = kDir + "ens_50.grib";

TEST(GribEnsemble, ListsTheMembersOfARealEnsFile) {
  auto vars = ListGribVariables(kEns50);
  ASSERT_TRUE(vars.ok()) << vars.status();
  ASSERT_EQ(vars->size(), 1u);
  EXPECT_EQ((*vars)[0].short_name, "z");
  std::vector<int> expected;
  for (int k = 0; k <= 50; ++k) expected.push_back(k);  // grib_ls: number 0..50
  EXPECT_EQ((*vars)[0].members, expected);
}

TEST(GribEnsemble, ListsTheMembersOfTheWindEnsemble) {
  auto vars = ListGribVariables(kEns3);
  ASSERT_TRUE(vars.ok()) << vars.status();
  ASSERT_EQ(vars->size(), 2u);
  for (const GribVariable& v : *vars) {
    EXPECT_THAT(v.members, ElementsAre(0, 1, 2)) << v.short_name;
    EXPECT_EQ(v.times_hours.size(), 9u);
  }
}

TEST(GribEnsemble, ADeterministicFileHasNoMembers) {
  auto vars =
      ListGribVariables(std::string(WXROUTE_DATA_DIR) + "/weather/gfs_1p00_2023060112_f000.grib2");
  ASSERT_TRUE(vars.ok()) << vars.status();
  for (const GribVariable& v : *vars) EXPECT_TRUE(v.members.empty()) << v.short_name;
}

TEST(GribEnsemble, SeveralMembersAndNoneChosenIsRefusedWithTheList) {
  auto r = ReadGribFile(kEns3);
  ASSERT_FALSE(r.ok());
  EXPECT_EQ(r.status().code(), absl::StatusCode::kInvalidArgument);
  EXPECT_THAT(r.status().message(), HasSubstr("holds 3 ensemble members (0, 1, 2)"));
  EXPECT_THAT(r.status().message(), HasSubstr("choose one member"));
}

TEST(GribEnsemble, EachMemberReadsTheValuesGribGetGives) {
  struct Expected {
    int member;
    double u, v;
  };
  const double t = ParseUtcHours("2017-09-07T06:00Z").value();
  for (const Expected& e : {Expected{0, -5.21883, 1.93457}, Expected{1, -5.73771, 2.12902},
                            Expected{2, -4.69994, 1.74011}}) {
    GribReadOptions options;
    options.member = e.member;
    auto r = ReadGribFile(kEns3, options);
    ASSERT_TRUE(r.ok()) << r.status();
    ASSERT_TRUE(r->fields.wind.has_value());
    EXPECT_EQ(r->fields.wind->times_hours().size(), 9u) << "one member's steps, not three";
    double uv[2];
    ASSERT_TRUE(r->fields.wind->Sample(25, -75, t, TimeInterpolation::kLinear, uv));
    EXPECT_NEAR(uv[0], e.u, 1e-5) << "member " << e.member;
    EXPECT_NEAR(uv[1], e.v, 1e-5) << "member " << e.member;
    EXPECT_THAT(r->notes, testing::Contains(HasSubstr("ensemble member " +
                                                      std::to_string(e.member) + " of the 3")));
  }
}

TEST(GribEnsemble, AMemberThatIsNotThereOrAFileWithoutMembersIsRefused) {
  GribReadOptions options;
  options.member = 7;
  auto r = ReadGribFile(kEns3, options);
  EXPECT_THAT(r.status().message(), HasSubstr("no ensemble member 7; it holds members 0, 1, 2"));
  options.member = 0;
  r = ReadGribFile(std::string(WXROUTE_DATA_DIR) + "/weather/gfs_1p00_2023060112_f000.grib2",
                   options);
  EXPECT_THAT(r.status().message(), HasSubstr("holds no ensemble members"));
  // A deterministic file without a member asked for reads as before.
  r = ReadGribFile(std::string(WXROUTE_DATA_DIR) + "/weather/gfs_1p00_2023060112_f000.grib2");
  EXPECT_TRUE(r.ok()) << r.status();
}

}  // namespace
}  // namespace wxroute
