// NetCDF reader and writer. Expected numbers for the real files were read with ncdump (the
// command is given with each) and unpacked by hand as raw * scale_factor + add_offset; they are
// never computed by the code under test. Files for the other cases are written here with the
// netCDF-C API, so their contents are stated in the test.
#include <netcdf.h>
#include <unistd.h>

#include <bit>
#include <cmath>
#include <cstdint>
#include <filesystem>
#include <fstream>
#include <limits>
#include <map>
#include <mutex>
#include <string>
#include <thread>
#include <vector>

#include "absl/strings/str_cat.h"
#include "absl/strings/str_join.h"
#include "core/common/time_utc.h"
#include "core/weather/netcdf_reader.h"
#include "core/weather/netcdf_writer.h"
#include "core/weather/synthetic_weather.h"
#include "gmock/gmock.h"
#include "gtest/gtest.h"
#include "tests/netcdf_test_files.h"
#include "tests/temp_dir.h"

namespace wxroute {
namespace {

using testing_support::Constant;
using testing_support::Coord;
using testing_support::Field;
using testing_support::Lat;
using testing_support::Lon;
using testing_support::NcCheck;
using testing_support::NumAtt;
using testing_support::SmallCoords;
using testing_support::Time;
using testing_support::Var;
using testing_support::WriteFile;

using ::testing::ElementsAre;
using ::testing::HasSubstr;
using ::testing::Not;

const std::string kWeatherData = std::string(WXROUTE_TEST_DATA_DIR) + "/weather/";
const std::string kGfs = kWeatherData + "gfs_1p00_10uv_cds_layout.nc";
const std::string kEraWind = kWeatherData + "erainterim_wind_2000-07_tahiti.nc";
const std::string kEraWave = kWeatherData + "erainterim_wave_2000-07_tahiti.nc";

// Packed values differ from the hand-unpacked doubles only by the float rounding.
constexpr double kTol = 1e-5;
constexpr float kNaN = std::numeric_limits<float>::quiet_NaN();

// A file in the test process's own scratch directory (one process per test case under CTest),
// removed at exit.
std::string TempPath(const std::string& name) {
  return testing_support::ProcessTempDir().File(name);
}

WeatherFileContents ReadOk(const std::string& path) {
  StatusOr<WeatherFileContents> r = ReadNetcdfFile(path);
  EXPECT_TRUE(r.ok()) << r.status();
  if (!r.ok()) return {};
  return *std::move(r);
}

void CopyPrefix(const std::string& from, const std::string& to, size_t bytes) {
  std::ifstream in(from, std::ios::binary);
  std::string data(bytes, '\0');
  in.read(data.data(), static_cast<std::streamsize>(bytes));
  data.resize(static_cast<size_t>(in.gcount()));
  std::ofstream out(to, std::ios::binary | std::ios::trunc);
  out << data;
}

std::string Notes(const WeatherFileContents& c) { return absl::StrJoin(c.notes, "\n"); }

Status ReadStatus(const std::string& path) { return ReadNetcdfFile(path).status(); }

// ---------------------------------------------------------------------------------------------
// Real files.

TEST(GfsCdsLayout, PackedShortsLatitudeDescendingGlobal) {
  const WeatherFileContents c = ReadOk(kGfs);
  EXPECT_EQ(c.format, "netcdf3");
  ASSERT_TRUE(c.fields.wind.has_value());
  EXPECT_FALSE(c.fields.waves.has_value());
  EXPECT_FALSE(c.fields.currents.has_value());
  const GriddedField& w = *c.fields.wind;
  EXPECT_EQ(w.components(), 2);
  // ncdump -v latitude,longitude: latitude = 90, 89, ..., -90; longitude 0, 1, ..., 359.
  EXPECT_EQ(w.grid().nlat, 181);
  EXPECT_EQ(w.grid().nlon, 360);
  EXPECT_DOUBLE_EQ(w.grid().lat0_deg, 90);
  EXPECT_DOUBLE_EQ(w.grid().dlat_deg, -1);
  EXPECT_DOUBLE_EQ(w.grid().lon0_deg, 0);
  EXPECT_DOUBLE_EQ(w.grid().dlon_deg, 1);
  EXPECT_TRUE(w.grid().IsGlobal());
  // ncdump -v time: time = 1081836 "hours since 1900-01-01 00:00:00.0"; 1900-01-01 is 613608 h
  // before 1970-01-01 (25567 days), so 468228 epoch hours = 2023-06-01T12Z.
  ASSERT_EQ(w.times_hours().size(), 1u);
  EXPECT_EQ(w.times_hours()[0], 468228.0);
  EXPECT_EQ(FormatUtcHours(w.times_hours()[0]), "2023-06-01T12:00Z");

  // ncdump -v u10,v10 -f c gfs_1p00_10uv_cds_layout.nc | grep -E
  // '\((0,0,0|0,40,350|0,90,0|0,135,180|0,180,359)\)'
  // u10: scale_factor 0.000715669967802481, add_offset 3.44918073923485;
  // v10: scale_factor 0.000729708696381976, add_offset 1.38138075112056.
  // u10(0,90,0) = -4597, v10(0,90,0) = 2741: 0N 0E.
  EXPECT_NEAR(w.value(0, 0, 90, 0), 0.15924589724684468, kTol);
  EXPECT_NEAR(w.value(0, 1, 90, 0), 3.3815122879035564, kTol);
  // u10(0,40,350) = -15705, v10(0,40,350) = -5276: 50N 10W.
  EXPECT_NEAR(w.value(0, 0, 40, 350), -7.790416105103114, kTol);
  EXPECT_NEAR(w.value(0, 1, 40, 350), -2.4685623309907454, kTol);
  // u10(0,135,180) = -7154, v10(0,135,180) = -12278: 45S 180E.
  EXPECT_NEAR(w.value(0, 0, 135, 180), -1.6707222104240995, kTol);
  EXPECT_NEAR(w.value(0, 1, 135, 180), -7.577982623057341, kTol);
  // u10(0,0,0) = -2151, v10(0,0,0) = -7866: the North Pole row.
  EXPECT_NEAR(w.value(0, 0, 0, 0), 1.9097746384917134, kTol);
  EXPECT_NEAR(w.value(0, 1, 0, 0), -4.358507854620063, kTol);
  // u10(0,180,359) = -5309, v10(0,180,359) = -8208: the South Pole row, last column.
  EXPECT_NEAR(w.value(0, 0, 180, 359), -0.3503111198285218, kTol);
  EXPECT_NEAR(w.value(0, 1, 180, 359), -4.608068228782699, kTol);

  // The same points through Sample, with longitudes in the other convention.
  double uv[2];
  ASSERT_TRUE(w.Sample(50, -10, 468228.0, TimeInterpolation::kLinear, uv));
  EXPECT_NEAR(uv[0], -7.790416105103114, kTol);
  EXPECT_NEAR(uv[1], -2.4685623309907454, kTol);
  ASSERT_TRUE(w.Sample(-45, -180, 468228.0, TimeInterpolation::kNearest, uv));
  EXPECT_NEAR(uv[0], -1.6707222104240995, kTol);
  EXPECT_NEAR(uv[1], -7.577982623057341, kTol);
}

TEST(GfsCdsLayout, ListVariables) {
  StatusOr<std::vector<NetcdfVariable>> vars = ListNetcdfVariables(kGfs);
  ASSERT_TRUE(vars.ok()) << vars.status();
  ASSERT_EQ(vars->size(), 5u);
  std::vector<std::string> names, roles;
  for (const NetcdfVariable& v : *vars) {
    names.push_back(v.name);
    roles.push_back(v.role);
  }
  EXPECT_THAT(names, ElementsAre("longitude", "latitude", "time", "u10", "v10"));
  EXPECT_THAT(roles, ElementsAre("", "", "", "wind_u", "wind_v"));
  EXPECT_EQ((*vars)[3].standard_name, "eastward_wind");
  EXPECT_EQ((*vars)[4].standard_name, "northward_wind");
  EXPECT_EQ((*vars)[3].units, "m s**-1");
  EXPECT_THAT((*vars)[3].shape, ElementsAre(1u, 181u, 360u));
  EXPECT_THAT((*vars)[0].shape, ElementsAre(360u));
  EXPECT_EQ((*vars)[2].units, "hours since 1900-01-01 00:00:00.0");
}

TEST(EraInterim, WindTahiti) {
  const WeatherFileContents c = ReadOk(kEraWind);
  EXPECT_EQ(c.format, "netcdf3");
  ASSERT_TRUE(c.fields.wind.has_value());
  EXPECT_FALSE(c.fields.waves.has_value());
  EXPECT_THAT(Notes(c), HasSubstr("t2m (2 metre temperature) ignored"));
  const GriddedField& w = *c.fields.wind;
  // ncdump -v latitude,longitude: latitude -9.75 ... -18 (12 rows, step -0.75), longitude
  // 210 ... 225 (21 columns, step 0.75).
  EXPECT_EQ(w.grid().nlat, 12);
  EXPECT_EQ(w.grid().nlon, 21);
  EXPECT_DOUBLE_EQ(w.grid().lat0_deg, -9.75);
  EXPECT_DOUBLE_EQ(w.grid().dlat_deg, -0.75);
  EXPECT_DOUBLE_EQ(w.grid().lon0_deg, 210);
  EXPECT_DOUBLE_EQ(w.grid().dlon_deg, 0.75);
  EXPECT_FALSE(w.grid().IsGlobal());
  // ncdump -v time: 880944, 880950, ..., 881274 hours since 1900-01-01 (56 values):
  // 880944 - 613608 = 267336 h = 2000-07-01T00Z; six-hourly in time order.
  const std::vector<double>& t = w.times_hours();
  ASSERT_EQ(t.size(), 56u);
  EXPECT_EQ(t.front(), 267336.0);
  EXPECT_EQ(FormatUtcHours(t.front()), "2000-07-01T00:00Z");
  EXPECT_EQ(FormatUtcHours(t.back()), "2000-07-14T18:00Z");
  for (size_t i = 1; i < t.size(); ++i) EXPECT_EQ(t[i] - t[i - 1], 6.0) << i;

  // ncdump -v u10,v10 -f c erainterim_wind_2000-07_tahiti.nc | grep -E
  // '\((0,10,1|27,6,8|55,0,20)\)' u10: scale 0.000266374117062056, offset -2.145802170518; v10:
  // scale 0.000189658743545006, offset -0.984353004268013. u10(0,10,1) = -10743, v10(0,10,1) =
  // 5951: 2000-07-01T00Z, 17.25S 210.75E (149.25W).
  EXPECT_NEAR(w.value(0, 0, 10, 1), -5.007459310115667, kTol);
  EXPECT_NEAR(w.value(0, 1, 10, 1), 0.14430617856831762, kTol);
  // u10(27,6,8) = -8138, v10(27,6,8) = 4608: 2000-07-07T18Z, 14.25S 216E.
  EXPECT_NEAR(w.value(27, 0, 6, 8), -4.313554735169012, kTol);
  EXPECT_NEAR(w.value(27, 1, 6, 8), -0.11040551401262533, kTol);
  // u10(55,0,20) = -17294, v10(55,0,20) = -563: 2000-07-14T18Z, 9.75S 225E.
  EXPECT_NEAR(w.value(55, 0, 0, 20), -6.752476150989196, kTol);
  EXPECT_NEAR(w.value(55, 1, 0, 20), -1.0911308768838515, kTol);
  double uv[2];
  ASSERT_TRUE(w.Sample(-14.25, -144, 267336.0 + 27 * 6, TimeInterpolation::kLinear, uv));
  EXPECT_NEAR(uv[0], -4.313554735169012, kTol);
  EXPECT_NEAR(uv[1], -0.11040551401262533, kTol);
}

TEST(EraInterim, WavesTahiti) {
  const WeatherFileContents c = ReadOk(kEraWave);
  ASSERT_TRUE(c.fields.waves.has_value());
  EXPECT_FALSE(c.fields.wind.has_value());
  EXPECT_THAT(Notes(c), HasSubstr("mwp (Mean wave period) ignored"));
  const GriddedField& w = *c.fields.waves;
  EXPECT_EQ(w.components(), 2);
  // ncdump -v latitude,longitude: latitude -9 ... -18 (7, step -1.5), longitude 210 ... 225
  // (11, step 1.5).
  EXPECT_EQ(w.grid().nlat, 7);
  EXPECT_EQ(w.grid().nlon, 11);
  EXPECT_DOUBLE_EQ(w.grid().lat0_deg, -9);
  EXPECT_DOUBLE_EQ(w.grid().dlat_deg, -1.5);
  EXPECT_DOUBLE_EQ(w.grid().lon0_deg, 210);
  EXPECT_DOUBLE_EQ(w.grid().dlon_deg, 1.5);
  // ncdump -v time: 124 values 880944 ... 881682 (2000-07-01T00Z ... 2000-07-31T18Z).
  ASSERT_EQ(w.times_hours().size(), 124u);
  EXPECT_EQ(w.times_hours().front(), 267336.0);
  EXPECT_EQ(FormatUtcHours(w.times_hours().back()), "2000-07-31T18:00Z");

  // ncdump -v swh,mwd -f c erainterim_wave_2000-07_tahiti.nc | grep -E
  // '\((0,0,0|0,5,2|61,3,5|123,6,10)\)' swh: scale 3.59581479941404e-05, offset 2.539119861197
  // (units "m"); mwd: scale 0.00227317701205285, offset 177.062187386103 (units "Degree true").
  // swh(0,0,0) = -7808, mwd(0,0,0) = -20397: 2000-07-01T00Z, 9S 210E.
  EXPECT_NEAR(w.value(0, 0, 0, 0), 2.2583586416587518, kTol);
  EXPECT_NEAR(w.value(0, 1, 0, 0), 130.696195871261, 1e-4);
  // swh(0,5,2) = -21923, mwd(0,5,2) = -3488: 16.5S 213E.
  EXPECT_NEAR(w.value(0, 0, 5, 2), 1.75080938272146, kTol);
  EXPECT_NEAR(w.value(0, 1, 5, 2), 169.13334596806266, 1e-4);
  // swh(61,3,5) = -17299, mwd(61,3,5) = 1192: 2000-07-16T06Z, 13.5S 217.5E.
  EXPECT_NEAR(w.value(61, 0, 3, 5), 1.9170798590463651, kTol);
  EXPECT_NEAR(w.value(61, 1, 3, 5), 179.77181438447, 1e-4);
  // swh(123,6,10) = -14740, mwd(123,6,10) = -21864: 2000-07-31T18Z, 18S 225E.
  EXPECT_NEAR(w.value(123, 0, 6, 10), 2.0090967597633704, kTol);
  EXPECT_NEAR(w.value(123, 1, 6, 10), 127.36144519457949, 1e-4);
  // `ncdump -v swh,mwd` prints no "_" (missing) value: the 1.5 degree grid has no land point.
  int missing = 0;
  for (size_t t = 0; t < 124; ++t) {
    for (int comp = 0; comp < 2; ++comp) {
      for (int r = 0; r < 7; ++r) {
        for (int col = 0; col < 11; ++col) missing += std::isnan(w.value(t, comp, r, col));
      }
    }
  }
  EXPECT_EQ(missing, 0);
}

// ---------------------------------------------------------------------------------------------
// Files written here: conventions of other producers.

TEST(WrittenFile, CmemsStyleKnotsDegreesCentimetres) {
  const std::string path = TempPath("cmems_style.nc");
  // Wind: (time, height=1, latitude descending, longitude -180..90 global) in knots; value
  // t*100 + row*10 + col knots.
  std::vector<double> wind_u, wind_v;
  for (int t = 0; t < 2; ++t) {
    for (int r = 0; r < 3; ++r) {
      for (int c = 0; c < 4; ++c) {
        wind_u.push_back(t * 100 + r * 10 + c);
        wind_v.push_back(-(t * 100 + r * 10 + c));
      }
    }
  }
  Var u10 = Field("u10", "knots", wind_u, {"time", "height", "lat", "lon"});
  u10.text.push_back({"standard_name", "eastward_wind"});
  Var v10 = Field("v10", "kt", wind_v, {"time", "height", "lat", "lon"});
  // Waves: (time, latitude ascending, longitude -180..180 with the wrap column).
  std::vector<double> hs(2 * 3 * 5, 1.5), dir(2 * 3 * 5, 90);
  hs[1 * 15 + 2 * 5 + 1] = -999;  // t=1, row 2, col 1: masked
  dir[0 * 15 + 0 * 5 + 3] = 370;  // t=0, row 0, col 3: read as 10
  dir[0 * 15 + 1 * 5 + 2] = -10;  // read as 350
  Var vhm0 = Field("VHM0", "m", hs, {"time", "latitude", "longitude"});
  vhm0.text.push_back({"standard_name", "sea_surface_wave_significant_height"});
  vhm0.num.push_back({"_FillValue", NC_FLOAT, {-999}});
  Var vmdr = Field("VMDR", "degree", dir, {"time", "latitude", "longitude"});
  vmdr.text.push_back({"standard_name", "sea_surface_wave_from_direction"});
  // Currents: (time_c "days since", depth=1, lat, lon) in cm s-1.
  Var uo = Field("uo", "cm s-1", Constant(50), {"time_c", "depth", "lat", "lon"});
  uo.text.push_back({"standard_name", "eastward_sea_water_velocity"});
  Var vo = Field("vo", "cm/s", Constant(-25), {"time_c", "depth", "lat", "lon"});
  vo.text.push_back({"standard_name", "northward_sea_water_velocity"});
  WriteFile(path,
            {Time({0, 6}, "hours since 2020-01-01 00:00:00"),
             Time({25567, 25567.25}, "days since 1950-01-01", "time_c"),
             {"height", {10}, {{"units", "m"}}},
             {"depth", {0.494}, {{"units", "m"}, {"positive", "down"}}},
             Lat({10, 0, -10}, "lat"),
             Lon({-180, -90, 0, 90}, "lon"),
             Lat({-10, 0, 10}),
             Lon({-180, -90, 0, 90, 180})},
            {u10, v10, vhm0, vmdr, uo, vo});

  const WeatherFileContents c = ReadOk(path);
  EXPECT_EQ(c.format, "netcdf4");
  ASSERT_TRUE(c.fields.wind && c.fields.waves && c.fields.currents);
  const std::string notes = Notes(c);
  EXPECT_THAT(notes, HasSubstr("u10: converted from knots"));
  EXPECT_THAT(notes, HasSubstr("vo: converted from cm/s"));
  EXPECT_THAT(notes, HasSubstr("dimension 'depth' (0.494 m)"));
  EXPECT_THAT(notes, HasSubstr("dimension 'height' (10 m)"));
  EXPECT_THAT(notes, HasSubstr("VHM0: 1 of 24 values missing"));

  const GriddedField& w = *c.fields.wind;
  EXPECT_DOUBLE_EQ(w.grid().lat0_deg, 10);
  EXPECT_DOUBLE_EQ(w.grid().dlat_deg, -10);
  EXPECT_DOUBLE_EQ(w.grid().lon0_deg, -180);
  EXPECT_DOUBLE_EQ(w.grid().dlon_deg, 90);
  EXPECT_TRUE(w.grid().IsGlobal());
  // 2020-01-01T00Z = 18262 days after 1970-01-01 = 438288 h.
  EXPECT_THAT(w.times_hours(), ElementsAre(438288.0, 438294.0));
  // 123 kn * 1852 m / 3600 s = 63.2766667 m/s; 5 kn = 2.5722222 m/s.
  EXPECT_NEAR(w.value(1, 0, 2, 3), 63.276666666666664, kTol);
  EXPECT_NEAR(w.value(1, 1, 2, 3), -63.276666666666664, kTol);
  EXPECT_NEAR(w.value(0, 0, 0, 0), 0, kTol);
  double uv[2];
  // Column 0 is 180W; 135E lies between 90E (column 3) and 180 (column 0 again).
  ASSERT_TRUE(w.Sample(10, 135, 438288.0, TimeInterpolation::kLinear, uv));
  EXPECT_NEAR(uv[0], 1.5 * 1852.0 / 3600.0, kTol);  // halfway between 3 kn and 0 kn

  const GriddedField& waves = *c.fields.waves;
  EXPECT_EQ(waves.grid().nlon, 4);  // the 180E column repeats 180W
  EXPECT_DOUBLE_EQ(waves.grid().dlat_deg, 10);
  EXPECT_TRUE(waves.grid().IsGlobal());
  EXPECT_THAT(notes, HasSubstr("the last 1 column(s) repeat the first"));
  EXPECT_FLOAT_EQ(waves.value(0, 0, 0, 0), 1.5f);
  EXPECT_TRUE(std::isnan(waves.value(1, 0, 2, 1)));
  EXPECT_FLOAT_EQ(waves.value(0, 1, 0, 3), 10.0f);
  EXPECT_FLOAT_EQ(waves.value(0, 1, 1, 2), 350.0f);
  EXPECT_FLOAT_EQ(waves.value(1, 1, 2, 1), 90.0f);

  const GriddedField& cur = *c.fields.currents;
  // 25567 days after 1950-01-01 = 2020-01-01T00Z; 25567.25 days = 06Z.
  EXPECT_THAT(cur.times_hours(), ElementsAre(438288.0, 438294.0));
  EXPECT_NEAR(cur.value(0, 0, 1, 1), 0.5, kTol);
  EXPECT_NEAR(cur.value(1, 1, 2, 3), -0.25, kTol);
}

// A wave direction given "towards" (CF sea_surface_wave_to_direction) is turned to "from"
// (+180, mod 360) when read: the field equals the one read from the same waves written "from".
TEST(WrittenFile, WaveDirectionTowardsIsTurnedToFrom) {
  // 2 times x 3 latitudes x 4 longitudes; every quadrant, the wrap at 0/360 and fractions.
  const std::vector<double> from = {0,  10,  90,  180, 270, 350,    359.5, 45.25,
                                    1,  179, 181, 300, 0.5, 200,    100,   30,
                                    60, 120, 240, 330, 5,   175.75, 185,   355};
  std::vector<double> to;
  for (size_t i = 0; i < from.size(); ++i) {
    const double t = std::fmod(from[i] + 180, 360);
    // Some written in -180..180, as some producers do.
    to.push_back(i % 3 == 0 && t > 180 ? t - 360 : t);
  }
  const std::vector<double> hs = Constant(2.0);
  std::vector<double> to_masked = to;
  to_masked[7] = -999;  // a missing direction stays missing
  std::vector<double> from_masked = from;
  from_masked[7] = -999;
  auto write = [&](const std::string& path, const std::vector<double>& dir, const char* standard) {
    Var h = Field("VHM0", "m", hs, {"time", "latitude", "longitude"});
    h.text.push_back({"standard_name", "sea_surface_wave_significant_height"});
    h.num.push_back({"_FillValue", NC_FLOAT, {-999}});
    Var d = Field("dir", "degree", dir, {"time", "latitude", "longitude"});
    d.text.push_back({"standard_name", standard});
    d.num.push_back({"_FillValue", NC_FLOAT, {-999}});
    WriteFile(path, SmallCoords(), {h, d});
  };
  const std::string from_path = TempPath("waves_from.nc");
  const std::string to_path = TempPath("waves_to.nc");
  write(from_path, from_masked, "sea_surface_wave_from_direction");
  write(to_path, to_masked, "sea_surface_wave_to_direction");

  const WeatherFileContents f = ReadOk(from_path);
  const WeatherFileContents t = ReadOk(to_path);
  ASSERT_TRUE(f.fields.waves && t.fields.waves);
  const GriddedField& a = *f.fields.waves;
  const GriddedField& b = *t.fields.waves;
  ASSERT_EQ(a.grid().nlat, b.grid().nlat);
  ASSERT_EQ(a.grid().nlon, b.grid().nlon);
  for (int k = 0; k < 2; ++k) {
    for (int r = 0; r < 3; ++r) {
      for (int c = 0; c < 4; ++c) {
        const size_t i = size_t(k * 12 + r * 4 + c);
        const float ad = a.value(k, 1, r, c), bd = b.value(k, 1, r, c);
        if (i == 7) {
          EXPECT_TRUE(std::isnan(ad) && std::isnan(bd)) << ad << " " << bd;
          continue;
        }
        EXPECT_FLOAT_EQ(bd, ad) << "time " << k << " row " << r << " col " << c;
        EXPECT_FLOAT_EQ(bd, float(from[i])) << i;
        EXPECT_GE(bd, 0.0f);
        EXPECT_LT(bd, 360.0f);
      }
    }
  }
  const std::string notes = Notes(t);
  EXPECT_THAT(notes, HasSubstr("dir: wave direction given towards (standard_name "
                               "sea_surface_wave_to_direction); turned to the direction the waves "
                               "come from (+180, mod 360)"));
  EXPECT_THAT(Notes(f), Not(HasSubstr("towards")));
  bool logged = false;
  for (const VariableChoice& ch : t.choices) {
    if (ch.role != "wave_from_direction") continue;
    logged = true;
    EXPECT_EQ(ch.variable, "dir");
    EXPECT_THAT(ch.reason, HasSubstr("sea_surface_wave_to_direction, turned to from"));
  }
  EXPECT_TRUE(logged);

  // With both, the "from" direction is used and the "towards" one is named as not used.
  const std::string both = TempPath("waves_both.nc");
  Var h = Field("VHM0", "m", hs, {"time", "latitude", "longitude"});
  h.text.push_back({"standard_name", "sea_surface_wave_significant_height"});
  Var d_from = Field("VMDR", "degree", from, {"time", "latitude", "longitude"});
  d_from.text.push_back({"standard_name", "sea_surface_wave_from_direction"});
  Var d_to = Field("VMDR_TO", "degree", to, {"time", "latitude", "longitude"});
  d_to.text.push_back({"standard_name", "sea_surface_wave_to_direction"});
  WriteFile(both, SmallCoords(), {h, d_to, d_from});
  const WeatherFileContents w = ReadOk(both);
  ASSERT_TRUE(w.fields.waves);
  EXPECT_FLOAT_EQ(w.fields.waves->value(0, 1, 0, 1), 10.0f);
  EXPECT_THAT(Notes(w), HasSubstr("variable VMDR_TO (wave direction towards) not used"));
}

TEST(WrittenFile, OscarStyleNames) {
  const std::string path = TempPath("oscar_style.nc");
  // OSCAR: u, v without standard_name in m/s, (time, depth=15 m, latitude, longitude) with
  // longitudes 20..420 and "days since 1992-10-05 00:00:00".
  std::vector<double> lon, u, v;
  for (int i = 0; i <= 20; ++i) lon.push_back(20 + 20 * i);
  for (int r = 0; r < 3; ++r) {
    for (int c = 0; c <= 20; ++c) {
      u.push_back(c % 18 * 0.01);
      v.push_back(r * 0.1);
    }
  }
  WriteFile(path,
            {Time({0}, "days since 1992-10-05 00:00:00"),
             {"depth", {15}, {{"units", "meter"}}},
             Lat({10, 0, -10}),
             Lon(lon)},
            {Field("u", "meter/sec", u, {"time", "depth", "latitude", "longitude"}),
             Field("v", "m/s", v, {"time", "depth", "latitude", "longitude"})},
            NC_CLOBBER | NC_64BIT_OFFSET);
  const WeatherFileContents c = ReadOk(path);
  EXPECT_EQ(c.format, "netcdf3");
  EXPECT_FALSE(c.fields.wind.has_value());
  ASSERT_TRUE(c.fields.currents.has_value());
  const GriddedField& cur = *c.fields.currents;
  // 1992-10-05 is 8313 days after 1970-01-01: 199512 h.
  EXPECT_THAT(cur.times_hours(), ElementsAre(199512.0));
  EXPECT_EQ(cur.grid().nlon, 18);  // 380..420 repeat 20..60
  EXPECT_DOUBLE_EQ(cur.grid().lon0_deg, 20);
  EXPECT_TRUE(cur.grid().IsGlobal());
  EXPECT_FLOAT_EQ(cur.value(0, 0, 0, 17), 0.17f);
  EXPECT_FLOAT_EQ(cur.value(0, 1, 2, 5), 0.2f);
  double uv[2];
  ASSERT_TRUE(cur.Sample(10, 0, 199512.0, TimeInterpolation::kLinear, uv));  // 0E = 360E
  EXPECT_NEAR(uv[0], 0.17, kTol);

  StatusOr<std::vector<NetcdfVariable>> vars = ListNetcdfVariables(path);
  ASSERT_TRUE(vars.ok()) << vars.status();
  std::vector<std::string> roles;
  for (const NetcdfVariable& var : *vars) roles.push_back(var.name + ":" + var.role);
  EXPECT_THAT(roles, ElementsAre("time:", "depth:", "latitude:", "longitude:", "u:current_u",
                                 "v:current_v"));
}

TEST(WrittenFile, PackedShortsMissingValidRangeAndZone) {
  const std::string path = TempPath("packed.nc");
  // Hs = raw * 0.001 + 2; -32767 is _FillValue, -9999 missing_value, 30001 above valid_max.
  std::vector<double> raw = Constant(1000);
  raw[0] = -32767;
  raw[1] = -9999;
  raw[2] = 30001;
  raw[3] = -2000;
  raw[23] = 30000;
  Var swh = Field("swh", "metres", raw);
  swh.type = NC_SHORT;
  swh.num = {{"scale_factor", NC_DOUBLE, {0.001}},
             {"add_offset", NC_DOUBLE, {2.0}},
             {"_FillValue", NC_SHORT, {-32767}},
             {"missing_value", NC_SHORT, {-9999}},
             {"valid_max", NC_SHORT, {30000}}};
  // The reference time carries a zone: 06:00+06:00 is 2000-01-01T00Z = 262968 h.
  WriteFile(path,
            {Time({0, 60}, "minutes since 2000-01-01T06:00:00+06:00"), Lat({-10, 0, 10}),
             Lon({0, 10, 20, 30})},
            {swh}, NC_CLOBBER);
  const WeatherFileContents c = ReadOk(path);
  ASSERT_TRUE(c.fields.waves.has_value());
  const GriddedField& w = *c.fields.waves;
  EXPECT_EQ(w.components(), 1);  // Hs only
  EXPECT_THAT(w.times_hours(), ElementsAre(262968.0, 262969.0));
  EXPECT_TRUE(std::isnan(w.value(0, 0, 0, 0)));
  EXPECT_TRUE(std::isnan(w.value(0, 0, 0, 1)));
  EXPECT_TRUE(std::isnan(w.value(0, 0, 0, 2)));
  EXPECT_NEAR(w.value(0, 0, 0, 3), 0.0, kTol);   // -2000 * 0.001 + 2
  EXPECT_NEAR(w.value(1, 0, 2, 3), 32.0, kTol);  // 30000 * 0.001 + 2
  EXPECT_NEAR(w.value(1, 0, 1, 1), 3.0, kTol);   // 1000 * 0.001 + 2
  EXPECT_THAT(Notes(c), HasSubstr("swh: 3 of 24 values missing"));
  // Masked points are never interpolated over.
  double out[1];
  EXPECT_FALSE(w.Sample(-10, 5, 262968.0, TimeInterpolation::kLinear, out));
  EXPECT_TRUE(w.Sample(0, 5, 262968.0, TimeInterpolation::kLinear, out));
}

TEST(WrittenFile, UnsignedShorts) {
  const std::string path = TempPath("unsigned.nc");
  std::vector<double> raw = Constant(1000);
  raw[0] = -25536;  // 40000 as unsigned
  raw[1] = -1;      // 65535, the _FillValue
  Var u = Field("u10", "m s-1", raw), v = Field("v10", "m s-1", Constant(0));
  u.type = NC_SHORT;
  u.text.push_back({"_Unsigned", "true"});
  u.num = {{"scale_factor", NC_DOUBLE, {0.001}}, {"_FillValue", NC_SHORT, {-1}}};
  WriteFile(path, SmallCoords(), {u, v}, NC_CLOBBER);
  const WeatherFileContents c = ReadOk(path);
  ASSERT_TRUE(c.fields.wind.has_value());
  EXPECT_NEAR(c.fields.wind->value(0, 0, 0, 0), 40.0, kTol);
  EXPECT_TRUE(std::isnan(c.fields.wind->value(0, 0, 0, 1)));
  EXPECT_NEAR(c.fields.wind->value(0, 0, 0, 2), 1.0, kTol);
}

// ---------------------------------------------------------------------------------------------
// Files written here that must be refused.

TEST(WrittenFileErrors, UnknownUnit) {
  const std::string path = TempPath("unknown_unit.nc");
  WriteFile(
      path, SmallCoords(),
      {Field("u10", "furlongs per fortnight", Constant(1)), Field("v10", "m s-1", Constant(1))});
  const Status s = ReadStatus(path);
  EXPECT_EQ(s.code(), absl::StatusCode::kInvalidArgument);
  EXPECT_THAT(s.message(), HasSubstr("u10"));
  EXPECT_THAT(s.message(), HasSubstr("'furlongs per fortnight'"));
  EXPECT_THAT(s.message(), HasSubstr(path));
}

TEST(WrittenFileErrors, MissingUnits) {
  const std::string path = TempPath("no_units.nc");
  Var swh = Field("swh", "", Constant(1));
  swh.text.clear();
  WriteFile(path, SmallCoords(), {swh});
  const Status s = ReadStatus(path);
  EXPECT_EQ(s.code(), absl::StatusCode::kInvalidArgument);
  EXPECT_THAT(s.message(), HasSubstr("swh"));
  EXPECT_THAT(s.message(), HasSubstr("no units"));
}

TEST(WrittenFileErrors, WindComponentsOnDifferentGrids) {
  const std::string path = TempPath("mismatched_grid.nc");
  std::vector<Coord> coords = SmallCoords();
  coords.push_back(Lat({-9, 1, 11}, "lat_v"));
  WriteFile(path, coords,
            {Field("u10", "m s-1", Constant(1)),
             Field("v10", "m s-1", Constant(1), {"time", "lat_v", "longitude"})});
  const Status s = ReadStatus(path);
  EXPECT_EQ(s.code(), absl::StatusCode::kInvalidArgument);
  EXPECT_THAT(s.message(), HasSubstr("wind components u10 and v10"));
  EXPECT_THAT(s.message(), HasSubstr("different grids"));
  EXPECT_THAT(s.message(), HasSubstr(path));
}

TEST(WrittenFileErrors, WindComponentsOnDifferentTimes) {
  const std::string path = TempPath("mismatched_time.nc");
  std::vector<Coord> coords = SmallCoords();
  coords.push_back(Time({0, 12}, "hours since 2020-01-01", "time_v"));
  WriteFile(path, coords,
            {Field("u10", "m s-1", Constant(1)),
             Field("v10", "m s-1", Constant(1), {"time_v", "latitude", "longitude"})});
  const Status s = ReadStatus(path);
  EXPECT_THAT(s.message(), HasSubstr("different time axes"));
  EXPECT_THAT(s.message(), HasSubstr("2020-01-01T12:00Z"));
}

TEST(WrittenFileErrors, LevelDimensionOfSizeTwo) {
  const std::string path = TempPath("two_levels.nc");
  std::vector<Coord> coords = SmallCoords();
  coords.push_back({"depth", {0.5, 10}, {{"units", "m"}}});
  WriteFile(path, coords,
            {Field("uo", "m s-1", Constant(1, 48), {"time", "depth", "latitude", "longitude"}),
             Field("vo", "m s-1", Constant(1, 48), {"time", "depth", "latitude", "longitude"})});
  const Status s = ReadStatus(path);
  EXPECT_EQ(s.code(), absl::StatusCode::kInvalidArgument);
  EXPECT_THAT(s.message(), HasSubstr("'depth' dimension of size 2"));
  EXPECT_THAT(s.message(), HasSubstr("uo"));
}

TEST(WrittenFileErrors, UnsupportedCalendarAndTimeUnits) {
  const std::string path = TempPath("calendar.nc");
  std::vector<Coord> coords = SmallCoords();
  coords[0].text = {{"units", "days since 2000-01-01"}, {"calendar", "360_day"}};
  WriteFile(path, coords, {Field("swh", "m", Constant(1))});
  Status s = ReadStatus(path);
  EXPECT_EQ(s.code(), absl::StatusCode::kInvalidArgument);
  EXPECT_THAT(s.message(), HasSubstr("calendar '360_day'"));

  coords[0].text = {{"units", "months since 2000-01-01"}};
  WriteFile(path, coords, {Field("swh", "m", Constant(1))});
  s = ReadStatus(path);
  EXPECT_THAT(s.message(), HasSubstr("time unit 'months'"));

  coords[0].text = {{"units", "hours since yesterday"}};
  WriteFile(path, coords, {Field("swh", "m", Constant(1))});
  s = ReadStatus(path);
  EXPECT_THAT(s.message(), HasSubstr("cannot read the reference time"));

  coords[0].text = {{"units", "hours since 1500-01-01"}};  // Julian in the standard calendar
  WriteFile(path, coords, {Field("swh", "m", Constant(1))});
  s = ReadStatus(path);
  EXPECT_THAT(s.message(), HasSubstr("1582-10-15"));

  // Proleptic Gregorian: 1500-01-01 is 171664 days before 1970-01-01.
  coords[0].text = {{"units", "days since 1500-01-01"}, {"calendar", "proleptic_gregorian"}};
  coords[0].values = {171664, 171665};
  WriteFile(path, coords, {Field("swh", "m", Constant(1))});
  const WeatherFileContents c = ReadOk(path);
  ASSERT_TRUE(c.fields.waves.has_value());
  EXPECT_THAT(c.fields.waves->times_hours(), ElementsAre(0.0, 24.0));
}

TEST(WrittenFileErrors, IrregularGridAndWrongOrder) {
  const std::string path = TempPath("irregular.nc");
  std::vector<Coord> coords = SmallCoords();
  coords[1].values = {0, 1, 2.5};
  WriteFile(path, coords, {Field("swh", "m", Constant(1))});
  Status s = ReadStatus(path);
  EXPECT_THAT(s.message(), HasSubstr("variable swh"));
  EXPECT_THAT(s.message(), HasSubstr("latitude axis is not regular"));

  WriteFile(path, SmallCoords(),
            {Field("swh", "m", Constant(1), {"time", "longitude", "latitude"})});
  s = ReadStatus(path);
  EXPECT_THAT(s.message(),
              HasSubstr("dimension 'longitude' (units 'degrees_east') is not latitude"));
  EXPECT_THAT(s.message(), HasSubstr("expected (time, [depth or height of size 1]"));
}

TEST(WrittenFileErrors, IncompletePairAndNothingUsable) {
  const std::string path = TempPath("incomplete.nc");
  WriteFile(path, SmallCoords(), {Field("u10", "m s-1", Constant(1))});
  Status s = ReadStatus(path);
  EXPECT_THAT(s.message(), HasSubstr("eastward wind variable u10 but no northward wind"));

  Var t2m = Field("t2m", "K", Constant(290));
  Var x_velocity = Field("uo", "m s-1", Constant(1));
  x_velocity.text.push_back({"standard_name", "sea_water_x_velocity"});
  WriteFile(path, SmallCoords(), {t2m, x_velocity});
  s = ReadStatus(path);
  EXPECT_EQ(s.code(), absl::StatusCode::kInvalidArgument);
  EXPECT_THAT(s.message(), HasSubstr("has no wind, wave or current variables"));
  EXPECT_THAT(s.message(), HasSubstr("t2m(time, latitude, longitude)"));
  EXPECT_THAT(s.message(), HasSubstr("uo(time, latitude, longitude) [sea_water_x_velocity]"));
  EXPECT_THAT(s.message(), HasSubstr(path));
}

// ---------------------------------------------------------------------------------------------
// Files that are not (whole) NetCDF.

TEST(BadFiles, MissingFile) {
  const std::string path = TempPath("does_not_exist.nc");
  const Status s = ReadStatus(path);
  EXPECT_EQ(s.code(), absl::StatusCode::kNotFound);
  EXPECT_THAT(s.message(), HasSubstr(path));
  EXPECT_EQ(ListNetcdfVariables(path).status().code(), absl::StatusCode::kNotFound);
}

TEST(BadFiles, EmptyTextAndDirectory) {
  const std::string empty = TempPath("empty.nc");
  { std::ofstream(empty, std::ios::trunc); }
  Status s = ReadStatus(empty);
  EXPECT_EQ(s.code(), absl::StatusCode::kInvalidArgument);
  EXPECT_THAT(s.message(), HasSubstr("is empty"));
  EXPECT_THAT(s.message(), HasSubstr(empty));

  const std::string text = TempPath("text.nc");
  { std::ofstream(text, std::ios::trunc) << "u10,v10\n1,2\n"; }
  s = ReadStatus(text);
  EXPECT_EQ(s.code(), absl::StatusCode::kInvalidArgument);
  EXPECT_THAT(s.message(), HasSubstr("is not a NetCDF file"));
  EXPECT_THAT(s.message(), HasSubstr(text));

  const std::string dir = TempPath("a_directory.nc");
  std::filesystem::create_directories(dir);
  s = ReadStatus(dir);
  EXPECT_EQ(s.code(), absl::StatusCode::kInvalidArgument);
  EXPECT_THAT(s.message(), HasSubstr("is a directory"));
}

TEST(BadFiles, TruncatedClassic) {
  // 264068 bytes in full (ls -l); netCDF-C itself would read the missing tail as zeros.
  const std::string cut_data = TempPath("gfs_cut_data.nc");
  CopyPrefix(kGfs, cut_data, 200000);
  Status s = ReadStatus(cut_data);
  EXPECT_EQ(s.code(), absl::StatusCode::kInvalidArgument);
  EXPECT_THAT(s.message(), HasSubstr("is truncated"));
  EXPECT_THAT(s.message(), HasSubstr("only 200000 bytes"));
  EXPECT_THAT(s.message(), HasSubstr(cut_data));
  EXPECT_EQ(ListNetcdfVariables(cut_data).status().code(), absl::StatusCode::kInvalidArgument);

  const std::string cut_one = TempPath("gfs_cut_one_byte.nc");
  CopyPrefix(kGfs, cut_one, 264067);
  EXPECT_THAT(ReadStatus(cut_one).message(), HasSubstr("is truncated"));

  const std::string cut_header = TempPath("gfs_cut_header.nc");
  CopyPrefix(kGfs, cut_header, 300);
  s = ReadStatus(cut_header);
  EXPECT_EQ(s.code(), absl::StatusCode::kInvalidArgument);
  EXPECT_THAT(s.message(), HasSubstr("ends inside its header"));

  const std::string four = TempPath("gfs_magic_only.nc");
  CopyPrefix(kGfs, four, 4);
  EXPECT_EQ(ReadStatus(four).code(), absl::StatusCode::kInvalidArgument);
}

TEST(BadFiles, CorruptClassicHeader) {
  const std::string path = TempPath("gfs_corrupt.nc");
  std::filesystem::copy_file(kGfs, path, std::filesystem::copy_options::overwrite_existing);
  std::filesystem::permissions(path, std::filesystem::perms::owner_write,
                               std::filesystem::perm_options::add);
  {
    std::fstream f(path, std::ios::binary | std::ios::in | std::ios::out);
    f.seekp(8);  // the dimension list tag (0x0000000A)
    f.write("\0\0\0\x07", 4);
  }
  const Status s = ReadStatus(path);
  EXPECT_EQ(s.code(), absl::StatusCode::kInvalidArgument);
  EXPECT_THAT(s.message(), HasSubstr("corrupt header"));
}

TEST(BadFiles, TruncatedNetcdf4) {
  const std::string whole = TempPath("nc4_whole.nc");
  WriteFile(whole, SmallCoords(),
            {Field("u10", "m s-1", Constant(1)), Field("v10", "m s-1", Constant(2))});
  ASSERT_TRUE(ReadNetcdfFile(whole).ok());
  const auto size = std::filesystem::file_size(whole);
  const std::string cut = TempPath("nc4_cut.nc");
  CopyPrefix(whole, cut, size_t(size / 2));
  const Status s = ReadStatus(cut);
  EXPECT_EQ(s.code(), absl::StatusCode::kInvalidArgument);
  EXPECT_THAT(s.message(), HasSubstr(cut));
  CopyPrefix(whole, cut, 100);
  EXPECT_EQ(ReadStatus(cut).code(), absl::StatusCode::kInvalidArgument);
}

// ---------------------------------------------------------------------------------------------
// Writer.

// Bit-for-bit equality of two fields' values (NaN where NaN).
void ExpectSameValues(const GriddedField& a, const GriddedField& b) {
  ASSERT_EQ(a.components(), b.components());
  ASSERT_EQ(a.times_hours(), b.times_hours());
  ASSERT_EQ(a.grid().nlat, b.grid().nlat);
  ASSERT_EQ(a.grid().nlon, b.grid().nlon);
  EXPECT_NEAR(a.grid().lat0_deg, b.grid().lat0_deg, 1e-9);
  EXPECT_NEAR(a.grid().dlat_deg, b.grid().dlat_deg, 1e-9);
  EXPECT_NEAR(a.grid().lon0_deg, b.grid().lon0_deg, 1e-9);
  EXPECT_NEAR(a.grid().dlon_deg, b.grid().dlon_deg, 1e-9);
  size_t differ = 0;
  for (size_t t = 0; t < a.times_hours().size(); ++t) {
    for (int c = 0; c < a.components(); ++c) {
      for (int r = 0; r < a.grid().nlat; ++r) {
        for (int col = 0; col < a.grid().nlon; ++col) {
          const float x = a.value(t, c, r, col), y = b.value(t, c, r, col);
          const bool same = std::isnan(x)
                                ? std::isnan(y)
                                : std::bit_cast<uint32_t>(x) == std::bit_cast<uint32_t>(y);
          differ += same ? 0 : 1;
        }
      }
    }
  }
  EXPECT_EQ(differ, 0u);
}

std::string GlobalText(const std::string& path, const char* name) {
  std::lock_guard<std::mutex> lock(NetcdfMutex());
  int ncid = -1;
  if (nc_open(path.c_str(), NC_NOWRITE, &ncid) != NC_NOERR) return "<cannot open>";
  size_t len = 0;
  std::string s;
  if (nc_inq_attlen(ncid, NC_GLOBAL, name, &len) == NC_NOERR) {
    s.resize(len);
    nc_get_att_text(ncid, NC_GLOBAL, name, s.data());
  }
  nc_close(ncid);
  return s;
}

TEST(Writer, SyntheticRoundTrip) {
  SyntheticWeatherSpec spec;
  spec.seed = 7;
  spec.region = {-22, -12, 170, 195};  // across the antimeridian
  spec.begin_hours = 267336;           // 2000-07-01T00Z
  spec.end_hours = 267336 + 48;
  spec.step_hours = 6;
  spec.resolution_deg = 0.5;
  StatusOr<WeatherFields> fields = MakeSyntheticFields(spec);
  ASSERT_TRUE(fields.ok()) << fields.status();
  const std::string path = TempPath("synthetic.nc");
  const Status w = WriteNetcdfWeather(path, *fields, "synthetic trade winds", "wxroute test");
  ASSERT_TRUE(w.ok()) << w;

  const WeatherFileContents c = ReadOk(path);
  EXPECT_EQ(c.format, "netcdf4");
  ASSERT_TRUE(c.fields.wind && c.fields.waves && c.fields.currents);
  ExpectSameValues(*fields->wind, *c.fields.wind);
  ExpectSameValues(*fields->waves, *c.fields.waves);
  ExpectSameValues(*fields->currents, *c.fields.currents);
  EXPECT_EQ(c.fields.wind->times_hours().size(), 9u);
  EXPECT_TRUE(c.notes.empty()) << Notes(c);

  EXPECT_EQ(GlobalText(path, "Conventions"), "CF-1.8");
  EXPECT_EQ(GlobalText(path, "title"), "synthetic trade winds");
  EXPECT_EQ(GlobalText(path, "source"), "wxroute test");
  EXPECT_THAT(GlobalText(path, "history"), HasSubstr("written by wxroute"));

  StatusOr<std::vector<NetcdfVariable>> vars = ListNetcdfVariables(path);
  ASSERT_TRUE(vars.ok()) << vars.status();
  std::vector<std::string> rows;
  for (const NetcdfVariable& v : *vars) {
    rows.push_back(absl::StrCat(v.name, "|", v.standard_name, "|", v.units, "|", v.role));
  }
  EXPECT_THAT(rows,
              ElementsAre("time|time|hours since 1970-01-01 00:00:00|",
                          "latitude|latitude|degrees_north|", "longitude|longitude|degrees_east|",
                          "u10|eastward_wind|m s-1|wind_u", "v10|northward_wind|m s-1|wind_v",
                          "swh|sea_surface_wave_significant_height|m|wave_height",
                          "mwd|sea_surface_wave_from_direction|degree|wave_from_direction",
                          "uo|eastward_sea_water_velocity|m s-1|current_u",
                          "vo|northward_sea_water_velocity|m s-1|current_v"));
}

StatusOr<GriddedField> MakeField(const std::string& name, LatLonGrid g, std::vector<double> times,
                                 int components, float first) {
  std::vector<float> v(times.size() * size_t(components) * size_t(g.nlat) * size_t(g.nlon));
  for (size_t i = 0; i < v.size(); ++i) v[i] = first + 0.25f * float(i);
  return GriddedField::Create(name, g, std::move(times), components, std::move(v));
}

TEST(Writer, DifferentGridsNaNAndHsOnly) {
  const LatLonGrid a{-10, 0.25, 5, 200, 0.25, 6};
  const LatLonGrid b{5, -1.5, 3, -150, 1.5, 4};  // north to south, other convention
  WeatherFields f;
  f.wind = *MakeField("wind", a, {100, 103, 106}, 2, -5);
  std::vector<float> hs(2 * 3 * 4, 1.25f);
  hs[5] = kNaN;
  f.waves = *GriddedField::Create("waves", b, {100, 106}, 1, hs);
  f.currents = *MakeField("currents", a, {99, 100}, 2, 0.5f);
  const std::string path = TempPath("grids.nc");
  ASSERT_TRUE(WriteNetcdfWeather(path, f, "t", "s").ok());

  const WeatherFileContents c = ReadOk(path);
  ASSERT_TRUE(c.fields.wind && c.fields.waves && c.fields.currents);
  ExpectSameValues(*f.wind, *c.fields.wind);
  ExpectSameValues(*f.waves, *c.fields.waves);
  ExpectSameValues(*f.currents, *c.fields.currents);
  EXPECT_EQ(c.fields.waves->components(), 1);
  EXPECT_TRUE(std::isnan(c.fields.waves->value(0, 0, 1, 1)));

  StatusOr<std::vector<NetcdfVariable>> vars = ListNetcdfVariables(path);
  ASSERT_TRUE(vars.ok());
  std::vector<std::string> names;
  for (const NetcdfVariable& v : *vars) names.push_back(v.name);
  EXPECT_THAT(names,
              ElementsAre("time", "latitude", "longitude", "u10", "v10", "time_waves",
                          "latitude_waves", "longitude_waves", "swh", "time_currents", "uo", "vo"));

  // NaN is stored as the _FillValue, the netCDF default float fill.
  std::lock_guard<std::mutex> lock(NetcdfMutex());
  int ncid = -1, varid = -1;
  ASSERT_EQ(nc_open(path.c_str(), NC_NOWRITE, &ncid), NC_NOERR);
  ASSERT_EQ(nc_inq_varid(ncid, "swh", &varid), NC_NOERR);
  float fill = 0, stored[24];
  EXPECT_EQ(nc_get_att_float(ncid, varid, "_FillValue", &fill), NC_NOERR);
  EXPECT_EQ(nc_get_var_float(ncid, varid, stored), NC_NOERR);
  nc_close(ncid);
  EXPECT_EQ(fill, 9.96921e36f);
  EXPECT_EQ(stored[5], fill);
  EXPECT_EQ(stored[4], 1.25f);
}

TEST(Writer, Errors) {
  EXPECT_EQ(WriteNetcdfWeather(TempPath("none.nc"), WeatherFields{}, "t", "s").code(),
            absl::StatusCode::kInvalidArgument);
  WeatherFields f;
  f.wind = *MakeField("wind", {0, 1, 2, 0, 1, 2}, {0}, 2, 0);
  const std::string path = TempPath("no_such_dir/out.nc");
  const Status s = WriteNetcdfWeather(path, f, "t", "s");
  EXPECT_EQ(s.code(), absl::StatusCode::kInvalidArgument);
  EXPECT_THAT(s.message(), HasSubstr(path));
  EXPECT_FALSE(std::filesystem::exists(path));
  f.wind = *MakeField("wind", {0, 1, 2, 0, 1, 2}, {0}, 3, 0);
  EXPECT_THAT(WriteNetcdfWeather(TempPath("three.nc"), f, "t", "s").message(),
              HasSubstr("3 components"));
}

// ---------------------------------------------------------------------------------------------
// Threads: every netCDF-C call is serialised by NetcdfMutex().

// Every value of a field, in storage order (NaN compared by bits, so missing cells count too).
std::vector<uint32_t> FieldBits(const std::optional<GriddedField>& field) {
  std::vector<uint32_t> bits;
  if (!field) return bits;
  const LatLonGrid& g = field->grid();
  for (size_t t = 0; t < field->times_hours().size(); ++t)
    for (int c = 0; c < field->components(); ++c)
      for (int i = 0; i < g.nlat; ++i)
        for (int j = 0; j < g.nlon; ++j) {
          bits.push_back(std::bit_cast<uint32_t>(field->value(t, c, i, j)));
        }
  return bits;
}

// Four threads read the wind and wave files five times each at once; every read must succeed
// and hold, bit for bit, the values and times of a read made alone beforehand.
TEST(Threads, ConcurrentReadsEqualASerialReadBitForBit) {
  const std::string paths[2] = {kEraWind, kEraWave};
  std::vector<uint32_t> serial[2];
  std::vector<double> serial_times[2];
  for (int f = 0; f < 2; ++f) {
    StatusOr<WeatherFileContents> c = ReadNetcdfFile(paths[f]);
    ASSERT_TRUE(c.ok()) << c.status();
    const std::optional<GriddedField>& field = f == 0 ? c->fields.wind : c->fields.waves;
    ASSERT_TRUE(field.has_value());
    serial[f] = FieldBits(field);
    serial_times[f] = field->times_hours();
    ASSERT_FALSE(serial[f].empty());
  }
  std::vector<std::thread> threads;
  std::vector<int> same(4, 0);
  for (int i = 0; i < 4; ++i) {
    threads.emplace_back([i, &same, &paths, &serial, &serial_times]() {
      const int f = i % 2;
      for (int k = 0; k < 5; ++k) {
        StatusOr<WeatherFileContents> c = ReadNetcdfFile(paths[f]);
        if (!c.ok()) continue;
        const std::optional<GriddedField>& field = f == 0 ? c->fields.wind : c->fields.waves;
        if (field && FieldBits(field) == serial[f] && field->times_hours() == serial_times[f])
          ++same[size_t(i)];
      }
    });
  }
  for (std::thread& t : threads) t.join();
  EXPECT_THAT(same, ElementsAre(5, 5, 5, 5));
}

}  // namespace
}  // namespace wxroute
