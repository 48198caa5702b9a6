// A peer router's own NetCDF file read with its own variable names: the 52North
// WeatherRoutingTool's test file (tests/data/weather/README.md), Copernicus Marine currents
// utotal/vtotal on (depth, time, latitude, longitude), waves VHM0/VMDR, and GFS 10 m wind under
// its THREDDS names on 7 heights.
//
// Every expected value was read with netCDF's own `ncdump` (netCDF 4.9.0), never with the reader
// under test:
//   ncdump -f c -v VAR cmems_gfs_baltic_2023-07-20_reduced.nc     each value with its indices
//   ncdump -v latitude,longitude,time,height_above_ground ...      the axes
// latitude  = 54.079, 54.162, ..., 54.992 (12, step 0.083); longitude = 13.079 ... 13.992;
// time = 0, 3, ..., 27 "hours since 2023-07-20T10:00:00"; height_above_ground = 10, 20, 30, 40,
// 50, 80, 100 (m): index 0 is the 10 m wind.
#include <gmock/gmock.h>
#include <gtest/gtest.h>
#include <netcdf.h>

#include <cmath>
#include <map>
#include <mutex>
#include <set>
#include <string>
#include <vector>

#include "core/common/time_utc.h"
#include "core/weather/dataset.h"
#include "core/weather/gridded_weather.h"
#include "core/weather/netcdf_reader.h"
#include "tests/temp_dir.h"
#include "tests/weather_test_support.h"

namespace wxroute {
namespace {

using ::testing::HasSubstr;

const std::string kFile =
    std::string(WXROUTE_TEST_DATA_DIR) + "/weather/cmems_gfs_baltic_2023-07-20_reduced.nc";

using testing_support::Hours;

// The values are doubles in the file, floats in the reader.
constexpr double kTol = 1e-6;

const VariableChoice* Choice(const WeatherFileContents& c, const std::string& role) {
  for (const VariableChoice& v : c.choices) {
    if (v.role == role) return &v;
  }
  return nullptr;
}

TEST(CmemsGfsFile, VariablesChosenByStandardNameThenKnownModelName) {
  auto c = ReadNetcdfFile(kFile);
  ASSERT_TRUE(c.ok()) << c.status();
  EXPECT_EQ(c->format, "netcdf4");
  ASSERT_TRUE(c->fields.wind.has_value());
  ASSERT_TRUE(c->fields.waves.has_value());
  ASSERT_TRUE(c->fields.currents.has_value());
  ASSERT_EQ(c->choices.size(), 6u);
  struct Expect {
    const char* role;
    const char* variable;
    const char* why;
  };
  for (const Expect& e : {
           Expect{"wind_u", "u-component_of_wind_height_above_ground",
                  "no standard_name; known model name u-component_of_wind_height_above_ground"},
           Expect{"wind_v", "v-component_of_wind_height_above_ground",
                  "no standard_name; known model name v-component_of_wind_height_above_ground"},
           Expect{"wave_height", "VHM0", "CF standard_name sea_surface_wave_significant_height"},
           Expect{"wave_from_direction", "VMDR",
                  "CF standard_name sea_surface_wave_from_direction"},
           Expect{"current_u", "utotal", "CF standard_name eastward_sea_water_velocity"},
           Expect{"current_v", "vtotal", "CF standard_name northward_sea_water_velocity"},
       }) {
    const VariableChoice* v = Choice(*c, e.role);
    ASSERT_NE(v, nullptr) << e.role;
    EXPECT_EQ(v->variable, e.variable);
    EXPECT_THAT(v->reason, HasSubstr(e.why));
  }
  EXPECT_THAT(Choice(*c, "wave_from_direction")->reason,
              HasSubstr("the direction the waves come from; units 'degree'"));
  EXPECT_THAT(Choice(*c, "current_u")->reason, HasSubstr("towards east; units 'm s-1'"));
  EXPECT_THAT(Choice(*c, "wind_v")->reason, HasSubstr("towards north; units 'm/s'"));
  // The level of each: the 10 m height of 7 for the wind, the single depth for the currents.
  EXPECT_THAT(c->notes, ::testing::Contains(HasSubstr(
                            "u-component_of_wind_height_above_ground: level 1 of 7 of dimension "
                            "'height_above_ground' (10 m) is used")));
  EXPECT_THAT(c->notes, ::testing::Contains(HasSubstr(
                            "utotal: the single level of dimension 'depth' (0.494025 m) is used")));
  EXPECT_THAT(c->notes, ::testing::Contains(HasSubstr("variable VTPK")));
  EXPECT_THAT(c->notes, ::testing::Contains(HasSubstr("variable thetao")));
}

TEST(CmemsGfsFile, ValuesMatchNcdump) {
  auto c = ReadNetcdfFile(kFile);
  ASSERT_TRUE(c.ok()) << c.status();
  const GriddedField& wind = *c->fields.wind;
  const GriddedField& waves = *c->fields.waves;
  const GriddedField& cur = *c->fields.currents;
  for (const GriddedField* f : {&wind, &waves, &cur}) {
    const LatLonGrid& g = f->grid();
    EXPECT_EQ(g.nlat, 12);
    EXPECT_EQ(g.nlon, 12);
    EXPECT_NEAR(g.lat0_deg, 54.079, 1e-9);
    EXPECT_NEAR(g.dlat_deg, 0.083, 1e-9);
    EXPECT_NEAR(g.lon0_deg, 13.079, 1e-9);
    EXPECT_NEAR(g.dlon_deg, 0.083, 1e-9);
    ASSERT_EQ(f->times_hours().size(), 10u);
    EXPECT_DOUBLE_EQ(f->times_hours().front(), Hours("2023-07-20T10:00Z"));
    EXPECT_DOUBLE_EQ(f->times_hours().back(), Hours("2023-07-21T13:00Z"));
  }
  // value(t, component, row, column); ncdump indices: wind (time, height, lat, lon), currents
  // (depth, time, lat, lon), waves (time, lat, lon).
  struct Cell {
    size_t t;
    int r, k;
    double a, b;  // u and v (or Hs and direction)
  };
  // u-/v-component_of_wind_height_above_ground(t, 0, r, k):
  for (const Cell& e : {Cell{0, 0, 0, 6.68603255831139, -1.79790224275592},
                        Cell{0, 0, 11, 6.4776813221739, -2.51643097756451},
                        Cell{0, 11, 0, 9.02582769527183, -0.797738233007847},
                        Cell{9, 0, 11, -0.762427678507476, -0.0198606444676774},
                        Cell{9, 11, 11, 5.31258504188525, 1.61612488053747}}) {
    EXPECT_NEAR(wind.value(e.t, 0, e.r, e.k), e.a, kTol) << e.t << " " << e.r << " " << e.k;
    EXPECT_NEAR(wind.value(e.t, 1, e.r, e.k), e.b, kTol) << e.t << " " << e.r << " " << e.k;
  }
  // The 20 m wind (height index 1) is not what was read: u(0,1,0,0) = 7.30435476792136.
  EXPECT_GT(std::fabs(double(wind.value(0, 0, 0, 0)) - 7.30435476792136), 0.5);
  // utotal/vtotal(0, t, r, k): towards east and north, as written.
  for (const Cell& e : {Cell{0, 0, 9, 0.0108582661976668, 0.0014901766022258},
                        Cell{0, 0, 11, 0.034380029092355, -0.0274791670036498},
                        Cell{0, 11, 10, -0.016143875433417, -0.0627783033913775},
                        Cell{9, 0, 10, 0.0184249640727433, 0.00426753080267463},
                        Cell{9, 11, 11, -0.0413482129067284, -0.100563402740632}}) {
    EXPECT_NEAR(cur.value(e.t, 0, e.r, e.k), e.a, kTol) << e.t << " " << e.r << " " << e.k;
    EXPECT_NEAR(cur.value(e.t, 1, e.r, e.k), e.b, kTol) << e.t << " " << e.r << " " << e.k;
  }
  // Land (Rugen's coast, `_` in ncdump): utotal(0,0,0,0) and VHM0(0,0,9) are missing.
  EXPECT_TRUE(std::isnan(cur.value(0, 0, 0, 0)));
  EXPECT_TRUE(std::isnan(waves.value(0, 0, 0, 9)));
  // VHM0/VMDR(t, r, k): Hs in m and the direction the waves come from, unchanged.
  for (const Cell& e : {Cell{0, 0, 11, 0.386573117158253, 299.650772254883},
                        Cell{0, 11, 9, 0.698321468222283, 276.045159115887},
                        Cell{9, 0, 11, 0.0927765328819756, 306.398040111979},
                        Cell{9, 11, 11, 0.55898901794114, 262.067102557945}}) {
    EXPECT_NEAR(waves.value(e.t, 0, e.r, e.k), e.a, kTol) << e.t << " " << e.r << " " << e.k;
    EXPECT_NEAR(waves.value(e.t, 1, e.r, e.k), e.b, 1e-4) << e.t << " " << e.r << " " << e.k;
  }
}

TEST(CmemsGfsFile, SampledAsWeatherWithDirectionsRight) {
  auto d = Dataset::FromFiles({kFile});
  ASSERT_TRUE(d.ok()) << d.status();
  const WeatherSource& w = *(*d)->weather();
  ASSERT_TRUE(w.has_waves());
  ASSERT_TRUE(w.has_currents());
  WeatherSample s;
  // At the grid point (54.992, 13.992) = row 11, column 11, at the first time.
  ASSERT_TRUE(w.Sample(54.992, 13.992, Hours("2023-07-20T10:00Z"), TimeInterpolation::kLinear,
                       {true, true}, &s));
  EXPECT_NEAR(s.wind_u_mps, 9.10065621366366, kTol);
  EXPECT_NEAR(s.wind_v_mps, -0.709333863004068, kTol);
  EXPECT_NEAR(s.hs_m, 0.656802355524701, kTol);
  // VMDR "from" 276.82 degrees (from the west): the sample's wave_from_deg.
  EXPECT_NEAR(s.wave_from_deg, 276.821340038413, 1e-3);
  // utotal -0.00492051215183684, vtotal -0.128882071080312: a current setting towards
  // atan2(u, v) = 182.19 degrees (south), kept as u/v towards.
  EXPECT_NEAR(s.current_u_mps, -0.00492051215183684, kTol);
  EXPECT_NEAR(s.current_v_mps, -0.128882071080312, kTol);
  EXPECT_NEAR(TowardsDirectionDeg(s.current_u_mps, s.current_v_mps),
              180 + std::atan2(0.00492051215183684, 0.128882071080312) * 180 / M_PI, 1e-4);
  // The dataset's files record the choice for the listings.
  ASSERT_EQ((*d)->files().size(), 1u);
  EXPECT_EQ((*d)->files()[0].choices.size(), 6u);
}

TEST(CmemsGfsFile, ListsRolesOfEveryVariable) {
  auto vars = ListNetcdfVariables(kFile);
  ASSERT_TRUE(vars.ok()) << vars.status();
  // The six the reader uses (the choices of VariablesChosenByStandardNameThenKnownModelName); every
  // other variable (coordinates, salinity, temperature, the peak period) has none.
  const std::map<std::string, std::string> roles = {
      {"u-component_of_wind_height_above_ground", "wind_u"},
      {"v-component_of_wind_height_above_ground", "wind_v"},
      {"VHM0", "wave_height"},
      {"VMDR", "wave_from_direction"},
      {"utotal", "current_u"},
      {"vtotal", "current_v"}};
  int used = 0;
  std::set<std::string> names;
  for (const NetcdfVariable& v : *vars) {
    names.insert(v.name);
    const auto it = roles.find(v.name);
    EXPECT_EQ(v.role, it == roles.end() ? "" : it->second) << v.name;
    if (!v.role.empty()) ++used;
  }
  EXPECT_EQ(used, 6);
  for (const char* name : {"so", "thetao", "VTPK", "latitude", "longitude", "time"}) {
    EXPECT_TRUE(names.count(name)) << name << " is not listed";
  }
}

// A small file written here with netCDF-C: 2 times, a level axis, 2 x 2 points; each data
// variable (name, standard_name or "", level dimension first or second) holds the value 1.
struct SmallVar {
  std::string name, standard_name;
  bool level_first = false;
};
void WriteSmall(const std::string& path, const char* level_name, std::vector<double> levels,
                const char* level_units, const std::vector<SmallVar>& vars) {
  std::lock_guard<std::mutex> lock(NetcdfMutex());
  int nc = -1, dt = -1, dz = -1, dy = -1, dx = -1;
  ASSERT_EQ(nc_create(path.c_str(), NC_CLOBBER | NC_NETCDF4, &nc), NC_NOERR);
  nc_def_dim(nc, "time", 2, &dt);
  nc_def_dim(nc, level_name, levels.size(), &dz);
  nc_def_dim(nc, "latitude", 2, &dy);
  nc_def_dim(nc, "longitude", 2, &dx);
  auto text = [&](int id, const char* key, const std::string& value) {
    nc_put_att_text(nc, id, key, value.size(), value.c_str());
  };
  int vt = -1, vz = -1, vy = -1, vx = -1;
  nc_def_var(nc, "time", NC_DOUBLE, 1, &dt, &vt);
  text(vt, "units", "hours since 2023-07-20 00:00:00");
  nc_def_var(nc, level_name, NC_DOUBLE, 1, &dz, &vz);
  text(vz, "units", level_units);
  nc_def_var(nc, "latitude", NC_DOUBLE, 1, &dy, &vy);
  text(vy, "units", "degrees_north");
  nc_def_var(nc, "longitude", NC_DOUBLE, 1, &dx, &vx);
  text(vx, "units", "degrees_east");
  std::vector<int> ids;
  for (const SmallVar& v : vars) {
    const int dims_tz[4] = {dt, dz, dy, dx}, dims_zt[4] = {dz, dt, dy, dx};
    int id = -1;
    ASSERT_EQ(nc_def_var(nc, v.name.c_str(), NC_FLOAT, 4, v.level_first ? dims_zt : dims_tz, &id),
              NC_NOERR);
    text(id, "units", "m s-1");
    if (!v.standard_name.empty()) text(id, "standard_name", v.standard_name);
    ids.push_back(id);
  }
  ASSERT_EQ(nc_enddef(nc), NC_NOERR);
  const double t[2] = {0, 3}, y[2] = {54, 55}, x[2] = {13, 14};
  nc_put_var_double(nc, vt, t);
  nc_put_var_double(nc, vz, levels.data());
  nc_put_var_double(nc, vy, y);
  nc_put_var_double(nc, vx, x);
  for (int id : ids) {
    const std::vector<float> ones(4 * levels.size() * 2, 1.0f);
    nc_put_var_float(nc, id, ones.data());
  }
  ASSERT_EQ(nc_close(nc), NC_NOERR);
}

TEST(VariableChoice, StandardNameBeforeKnownNameAndLevels) {
  const testing_support::ScopedTempDir tmp;
  const std::string path = tmp.File("small.nc");
  // u10/v10 without standard_name against uas/vas with it: the standard_name wins; the level of
  // size 1 may come before the time.
  WriteSmall(
      path, "height", {10}, "m",
      {{"u10", ""}, {"v10", ""}, {"uas", "eastward_wind", true}, {"vas", "northward_wind", true}});
  auto c = ReadNetcdfFile(path);
  ASSERT_TRUE(c.ok()) << c.status();
  ASSERT_EQ(c->choices.size(), 2u);
  EXPECT_EQ(c->choices[0].variable, "uas");
  EXPECT_THAT(c->choices[0].reason, HasSubstr("CF standard_name eastward_wind"));
  EXPECT_EQ(c->choices[1].variable, "vas");
  EXPECT_THAT(c->notes, ::testing::Contains(HasSubstr("variable u10 would also serve as wind_u")));

  // Wind on several heights without 10 m, or on depths: refused, naming the dimension.
  WriteSmall(path, "height", {20, 30}, "m", {{"u10", ""}, {"v10", ""}});
  auto no10 = ReadNetcdfFile(path);
  EXPECT_EQ(no10.status().code(), absl::StatusCode::kInvalidArgument);
  EXPECT_THAT(no10.status().message(), HasSubstr("a 'height' dimension of size 2"));
  WriteSmall(path, "depth", {0.5, 10}, "m",
             {{"uo", "eastward_sea_water_velocity"}, {"vo", "northward_sea_water_velocity"}});
  auto depths = ReadNetcdfFile(path);
  EXPECT_EQ(depths.status().code(), absl::StatusCode::kInvalidArgument);
  EXPECT_THAT(depths.status().message(), HasSubstr("a 'depth' dimension of size 2"));
  // Heights 10 and 20 m: the wind is read at 10 m.
  WriteSmall(path, "height", {20, 10}, "m", {{"u10", ""}, {"v10", ""}});
  auto at10 = ReadNetcdfFile(path);
  ASSERT_TRUE(at10.ok()) << at10.status();
  EXPECT_THAT(at10->notes, ::testing::Contains(HasSubstr("level 2 of 2 of dimension 'height'")));
}

}  // namespace
}  // namespace wxroute
