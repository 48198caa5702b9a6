// NetCDF ensembles (core/weather/netcdf_reader.h, docs/ensembles.md "Ensemble datasets"): a
// member dimension (number, realization, ensemble, or a coordinate of CF standard_name
// realization) read member by member, as an ensemble dataset, and the refusals. The files are
// written here with the netCDF-C API, so the values are those of the arrays below; each member's
// values are also checked against `ncdump -v` (netcdf-bin) as an independent reading.
#include <netcdf.h>

#include <algorithm>
#include <cctype>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <string>
#include <vector>

#include "absl/strings/str_format.h"
#include "absl/strings/str_join.h"
#include "absl/strings/str_split.h"
#include "core/common/time_utc.h"
#include "core/weather/dataset.h"
#include "core/weather/netcdf_reader.h"
#include "gmock/gmock.h"
#include "gtest/gtest.h"
#include "tests/netcdf_test_files.h"
#include "tests/process_support.h"
#include "tests/temp_dir.h"

namespace wxroute {
namespace {

using testing_support::NcCheck;

namespace fs = std::filesystem;
using ::testing::ElementsAre;
using ::testing::HasSubstr;

constexpr int kTimes = 3, kLats = 3, kLons = 4;
const double kLat[kLats] = {10, 11, 12};
const double kLon[kLons] = {20, 21, 22, 23};
const double kHours[kTimes] = {0, 6, 12};  // hours since 2020-01-01
const double kEpoch2020 = 438288;          // 2020-01-01T00Z in epoch hours

// The wind u written for member index m at (t, r, k); v is -u / 2.
float U(int m, int t, int r, int k) { return float(10 * m + 2 * t + r + 0.25 * k); }

struct Layout {
  std::string member_dim = "number";
  std::vector<double> numbers = {0, 1, 2};  // its coordinate values; empty: no coordinate
  std::string member_standard_name;
  bool member_first = true;    // (member, time, lat, lon); else (time, member, lat, lon)
  bool waves_without = false;  // a swh/mwd pair without the member dimension
  bool v_without = false;      // v10 without the member dimension
  int members_without_coordinate = 3;
};

void Write(const std::string& path, const Layout& l) {
  const int members = l.numbers.empty() ? l.members_without_coordinate : int(l.numbers.size());
  int nc = 0, dm = 0, dt = 0, dy = 0, dx = 0;
  NcCheck(nc_create(path.c_str(), NC_CLOBBER | NC_NETCDF4, &nc), path);
  NcCheck(nc_def_dim(nc, l.member_dim.c_str(), size_t(members), &dm), "member dim");
  NcCheck(nc_def_dim(nc, "time", kTimes, &dt), "time");
  NcCheck(nc_def_dim(nc, "latitude", kLats, &dy), "lat");
  NcCheck(nc_def_dim(nc, "longitude", kLons, &dx), "lon");
  auto text = [&](int var, const char* name, const std::string& value) {
    NcCheck(nc_put_att_text(nc, var, name, value.size(), value.c_str()), name);
  };
  int vm = -1, vt = 0, vy = 0, vx = 0;
  if (!l.numbers.empty()) {
    NcCheck(nc_def_var(nc, l.member_dim.c_str(), NC_INT, 1, &dm, &vm), "member var");
    if (!l.member_standard_name.empty()) text(vm, "standard_name", l.member_standard_name);
  }
  NcCheck(nc_def_var(nc, "time", NC_DOUBLE, 1, &dt, &vt), "time var");
  text(vt, "units", "hours since 2020-01-01 00:00:00");
  NcCheck(nc_def_var(nc, "latitude", NC_DOUBLE, 1, &dy, &vy), "lat var");
  text(vy, "units", "degrees_north");
  NcCheck(nc_def_var(nc, "longitude", NC_DOUBLE, 1, &dx, &vx), "lon var");
  text(vx, "units", "degrees_east");
  const int with[4] = {l.member_first ? dm : dt, l.member_first ? dt : dm, dy, dx};
  const int without[3] = {dt, dy, dx};
  int vu = 0, vv = 0, vh = 0, vd = 0;
  NcCheck(nc_def_var(nc, "u10", NC_FLOAT, 4, with, &vu), "u10");
  text(vu, "units", "m s-1");
  NcCheck(nc_def_var(nc, "v10", NC_FLOAT, l.v_without ? 3 : 4, l.v_without ? without : with, &vv),
          "v10");
  text(vv, "units", "m s-1");
  if (l.waves_without) {
    NcCheck(nc_def_var(nc, "swh", NC_FLOAT, 3, without, &vh), "swh");
    text(vh, "units", "m");
    NcCheck(nc_def_var(nc, "mwd", NC_FLOAT, 3, without, &vd), "mwd");
    text(vd, "units", "degree");
  }
  NcCheck(nc_enddef(nc), "enddef");
  if (vm >= 0) {
    std::vector<int> n(l.numbers.begin(), l.numbers.end());
    NcCheck(nc_put_var_int(nc, vm, n.data()), "members");
  }
  NcCheck(nc_put_var_double(nc, vt, kHours), "times");
  NcCheck(nc_put_var_double(nc, vy, kLat), "lats");
  NcCheck(nc_put_var_double(nc, vx, kLon), "lons");
  std::vector<float> u, v;  // in the file's dimension order
  const int outer = l.member_first ? members : kTimes, inner = l.member_first ? kTimes : members;
  for (int a = 0; a < outer; ++a)
    for (int b = 0; b < inner; ++b)
      for (int r = 0; r < kLats; ++r)
        for (int k = 0; k < kLons; ++k) {
          const int m = l.member_first ? a : b, t = l.member_first ? b : a;
          u.push_back(U(m, t, r, k));
          v.push_back(-U(m, t, r, k) / 2);
        }
  NcCheck(nc_put_var_float(nc, vu, u.data()), "u");
  if (l.v_without) v.resize(size_t(kTimes) * kLats * kLons);
  NcCheck(nc_put_var_float(nc, vv, v.data()), "v");
  if (l.waves_without) {
    std::vector<float> h(size_t(kTimes) * kLats * kLons, 1.5f), d(h.size(), 90.f);
    NcCheck(nc_put_var_float(nc, vh, h.data()), "swh");
    NcCheck(nc_put_var_float(nc, vd, d.data()), "mwd");
  }
  NcCheck(nc_close(nc), "close");
}

// The values of `var` as `ncdump -v var` prints them, in file order.
std::vector<double> Ncdump(const std::string& path, const std::string& var) {
  const std::string cmd = "ncdump -v " + var + " '" + path + "'";
  const testing_support::CliRun run = testing_support::RunCommand(cmd);
  EXPECT_EQ(run.exit_code, 0) << cmd;
  const std::string& out = run.out;
  const size_t start = out.find(" " + var + " =", out.find("data:"));
  EXPECT_NE(start, std::string::npos) << out;
  if (start == std::string::npos) return {};
  const size_t eq = out.find('=', start), end = out.find(';', eq);
  std::vector<double> values;
  for (absl::string_view part : absl::StrSplit(out.substr(eq + 1, end - eq - 1), ',')) {
    std::string s(part);
    s.erase(std::remove_if(s.begin(), s.end(), [](char c) { return std::isspace(c); }), s.end());
    if (!s.empty()) values.push_back(std::stod(s));
  }
  return values;
}

class NetcdfEnsembleTest : public ::testing::Test {
 protected:
  std::string Path(const std::string& name) const { return (dir_ / name).string(); }
  const testing_support::ScopedTempDir tmp_;
  const fs::path dir_{tmp_.path()};
};

TEST_F(NetcdfEnsembleTest, EachMemberIsReadAsWrittenAndAsNcdumpPrintsIt) {
  const std::string path = Path("ens.nc");
  Write(path, Layout{});
  auto numbers = ListNetcdfMembers(path);
  ASSERT_TRUE(numbers.ok()) << numbers.status();
  EXPECT_THAT(*numbers, ElementsAre(0, 1, 2));
  const std::vector<double> dumped = Ncdump(path, "u10");  // (number, time, lat, lon)
  ASSERT_EQ(dumped.size(), size_t(3 * kTimes * kLats * kLons));
  for (int m = 0; m < 3; ++m) {
    NetcdfReadOptions options;
    options.member = m;
    auto c = ReadNetcdfFile(path, options);
    ASSERT_TRUE(c.ok()) << c.status();
    ASSERT_TRUE(c->fields.wind.has_value());
    const GriddedField& w = *c->fields.wind;
    ASSERT_EQ(w.times_hours().size(), size_t(kTimes));
    EXPECT_DOUBLE_EQ(w.times_hours()[1], kEpoch2020 + 6);
    EXPECT_EQ(w.grid().nlat, kLats);
    EXPECT_EQ(w.grid().nlon, kLons);
    for (int t = 0; t < kTimes; ++t) {
      for (int r = 0; r < kLats; ++r) {
        for (int k = 0; k < kLons; ++k) {
          EXPECT_FLOAT_EQ(w.value(t, 0, r, k), U(m, t, r, k)) << m << " " << t << r << k;
          EXPECT_FLOAT_EQ(w.value(t, 1, r, k), -U(m, t, r, k) / 2);
          EXPECT_NEAR(w.value(t, 0, r, k), dumped[((m * kTimes + t) * kLats + r) * kLons + k],
                      1e-5);
        }
      }
    }
    EXPECT_THAT(absl::StrJoin(c->notes, "\n"),
                HasSubstr(absl::StrFormat("member %d (index %d of dimension 'number')", m, m)));
  }
}

TEST_F(NetcdfEnsembleTest, MemberDimensionsByNameOrStandardNameInEitherPlace) {
  struct Case {
    std::string dim, standard_name;
    std::vector<double> numbers;
    bool member_first;
  };
  for (const Case& c : {Case{"realization", "", {5, 7, 9}, false}, Case{"ensemble", "", {}, true},
                        Case{"member", "realization", {0, 3, 1}, false}}) {
    Layout l;
    l.member_dim = c.dim;
    l.member_standard_name = c.standard_name;
    l.numbers = c.numbers;
    l.member_first = c.member_first;
    const std::string path = Path(c.dim + ".nc");
    Write(path, l);
    auto numbers = ListNetcdfMembers(path);
    ASSERT_TRUE(numbers.ok()) << c.dim << ": " << numbers.status();
    std::vector<int> expected;
    for (double n : c.numbers) expected.push_back(int(n));
    if (expected.empty()) expected = {0, 1, 2};  // no coordinate: the indices
    std::vector<int> sorted = expected;
    std::sort(sorted.begin(), sorted.end());
    EXPECT_EQ(*numbers, sorted) << c.dim;
    // The second member written, by its number.
    NetcdfReadOptions options;
    options.member = expected[1];
    auto r = ReadNetcdfFile(path, options);
    ASSERT_TRUE(r.ok()) << c.dim << ": " << r.status();
    EXPECT_FLOAT_EQ(r->fields.wind->value(2, 0, 1, 3), U(1, 2, 1, 3)) << c.dim;
    // ncdump's reading of the same point, (time, member, lat, lon) or (member, time, ...).
    const std::vector<double> dumped = Ncdump(path, "u10");
    const size_t at = c.member_first ? ((1 * kTimes + 2) * kLats + 1) * kLons + 3
                                     : ((2 * 3 + 1) * kLats + 1) * kLons + 3;
    ASSERT_GT(dumped.size(), at);
    EXPECT_NEAR(r->fields.wind->value(2, 0, 1, 3), dumped[at], 1e-5) << c.dim;
  }
}

TEST_F(NetcdfEnsembleTest, MemberChoicesAndMixedMemberDimensionsAreRefusedClearly) {
  const std::string path = Path("ens.nc");
  Write(path, Layout{});
  auto none = ReadNetcdfFile(path);
  ASSERT_FALSE(none.ok());
  EXPECT_EQ(none.status().code(), absl::StatusCode::kInvalidArgument);
  EXPECT_THAT(none.status().message(),
              HasSubstr("holds 3 ensemble members (dimension 'number': 0, 1, 2); choose one"));
  NetcdfReadOptions options;
  options.member = 4;
  EXPECT_THAT(ReadNetcdfFile(path, options).status().message(),
              HasSubstr("has no member 4; its members ('number'): 0, 1, 2"));

  Layout waves;
  waves.waves_without = true;
  Write(Path("waves.nc"), waves);
  for (const auto& s : {ListNetcdfMembers(Path("waves.nc")).status(),
                        ReadNetcdfFile(Path("waves.nc"), options).status()}) {
    EXPECT_EQ(s.code(), absl::StatusCode::kInvalidArgument);
    EXPECT_THAT(s.message(), HasSubstr("u10 ('number'), v10 ('number') have a member dimension "
                                       "but swh, mwd do not"));
  }
  Layout v;
  v.v_without = true;
  Write(Path("v.nc"), v);
  EXPECT_THAT(ListNetcdfMembers(Path("v.nc")).status().message(),
              HasSubstr("u10 ('number') has a member dimension but v10 does not"));

  for (const std::vector<double>& numbers : {std::vector<double>{0, 2, 2}, {0, 1000, 1}}) {
    Layout bad;
    bad.numbers = numbers;
    Write(Path("bad.nc"), bad);
    EXPECT_THAT(ListNetcdfMembers(Path("bad.nc")).status().message(),
                HasSubstr(absl::StrFormat("member coordinate 'number' holds %g; member numbers "
                                          "must be whole, unique and 0 to 999",
                                          numbers[1] == 2 ? 2.0 : 1000.0)));
  }

  Layout many;
  many.numbers.clear();
  many.members_without_coordinate = kMaxDatasetMembers + 1;
  Write(Path("many.nc"), many);
  auto m = ListNetcdfMembers(Path("many.nc"));
  EXPECT_EQ(m.status().code(), absl::StatusCode::kInvalidArgument);
  EXPECT_THAT(m.status().message(),
              HasSubstr("member dimension 'number' has 201 members; 1 to 200 are allowed"));
  // A dataset names the same problem.
  EXPECT_THAT(Dataset::FromFiles({Path("many.nc")}).status().message(),
              HasSubstr("has 201 members; 1 to 200 are allowed"));
}

// u and v of `w` at grid point (r, k) and time step t, sampled.
void ExpectWind(const WeatherSource& w, int m, int t, int r, int k) {
  WeatherSample s;
  ASSERT_TRUE(w.Sample(kLat[r], kLon[k], kEpoch2020 + kHours[t], TimeInterpolation::kLinear,
                       {false, false}, &s));
  EXPECT_NEAR(s.wind_u_mps, U(m, t, r, k), 1e-5);
  EXPECT_NEAR(s.wind_v_mps, -U(m, t, r, k) / 2, 1e-5);
}

TEST_F(NetcdfEnsembleTest, ANetcdfFileWithMembersIsAnEnsembleDataset) {
  Layout l;
  l.numbers = {0, 4, 8};
  l.member_first = false;
  Write(Path("ens.nc"), l);
  auto d = Dataset::FromFiles({Path("ens.nc")});
  ASSERT_TRUE(d.ok()) << d.status();
  const auto& members = (*d)->members();
  ASSERT_EQ(members.size(), 3u);
  EXPECT_EQ(members[0].label, "control");
  EXPECT_EQ(members[1].number, 4);
  EXPECT_EQ(members[2].label, "member 8");
  for (int i = 0; i < 3; ++i) ExpectWind(*members[i].weather, i, 1, 2, 1);
  ExpectWind(*(*d)->weather(), 0, 2, 0, 3);
  ASSERT_EQ((*d)->files().size(), 1u);
  EXPECT_EQ((*d)->files()[0].format, "netcdf4");

  // A manifest choosing two of them from the shared file.
  std::ofstream(dir_ / "m.json") << R"({"id": "e", "description": "d", "licence": "l",
      "files": [{"path": "ens.nc"}], "members": [{"number": 8}, {"number": 0}]})";
  auto two = Dataset::FromManifest((dir_ / "m.json").string());
  ASSERT_TRUE(two.ok()) << two.status();
  ASSERT_EQ((*two)->members().size(), 2u);
  EXPECT_EQ((*two)->members()[0].number, 0);
  ExpectWind(*(*two)->members()[1].weather, 2, 0, 1, 1);
  // A member the file lacks, named.
  std::ofstream(dir_ / "m3.json") << R"({"id": "e", "description": "d", "licence": "l",
      "files": [{"path": "ens.nc"}], "members": [{"number": 3}]})";
  EXPECT_THAT(Dataset::FromManifest((dir_ / "m3.json").string()).status().message(),
              HasSubstr("dataset e, member 3: NetCDF file"));

  // One member only: a deterministic dataset of that member.
  Layout one;
  one.numbers = {0};
  Write(Path("one.nc"), one);
  auto single = Dataset::FromFiles({Path("one.nc")});
  ASSERT_TRUE(single.ok()) << single.status();
  EXPECT_TRUE((*single)->members().empty());
  ExpectWind(*(*single)->weather(), 0, 1, 1, 1);
}

}  // namespace
}  // namespace wxroute
