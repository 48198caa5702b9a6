// The weather formats. The same weather in two formats: the CDS-layout NetCDF was made from the
// GFS GRIB2 file by ecCodes' grib_to_netcdf, so both readers must give the same field (to the
// NetCDF's packing precision), and the datasets built on them must sample alike. And the
// weather-format layer both readers share: the unit table (core/weather/weather_units.h), CF
// time units and civil dates (core/weather/cf_time.h) and the grid comparison (SameGrid,
// core/weather/gridded_field.h), each checked directly and through the NetCDF reader on files
// written here. Expected numbers are worked out by hand in the comments, never by the code
// under test.
#include <gtest/gtest.h>

#include <cmath>
#include <optional>
#include <string>
#include <vector>

#include "core/common/time_utc.h"
#include "core/common/units.h"
#include "core/weather/cf_time.h"
#include "core/weather/dataset.h"
#include "core/weather/gridded_field.h"
#include "core/weather/netcdf_reader.h"
#include "core/weather/weather_units.h"
#include "gmock/gmock.h"
#include "tests/netcdf_test_files.h"
#include "tests/temp_dir.h"

namespace wxroute {
namespace {

const std::string kDir = std::string(WXROUTE_TEST_DATA_DIR) + "/weather/";

TEST(Formats, CdsNetcdfAndItsGribAgreeEverywhere) {
  auto grib = ReadWeatherFile(kDir + "gfs_1p00_2023060112_f000.grib2");
  auto nc = ReadWeatherFile(kDir + "gfs_1p00_10uv_cds_layout.nc");
  ASSERT_TRUE(grib.ok()) << grib.status();
  ASSERT_TRUE(nc.ok()) << nc.status();
  EXPECT_EQ(grib->format, "grib2");
  EXPECT_EQ(nc->format, "netcdf3");
  const GriddedField& g = *grib->fields.wind;
  const GriddedField& n = *nc->fields.wind;
  ASSERT_EQ(g.times_hours(), n.times_hours());
  EXPECT_EQ(g.times_hours()[0], *ParseUtcHours("2023-06-01T12:00Z"));
  ASSERT_EQ(g.grid().nlat, n.grid().nlat);
  ASSERT_EQ(g.grid().nlon, n.grid().nlon);
  // Packed shorts: u10 scale 7.157e-4, v10 scale 7.297e-4 (ncdump -h): half a step each.
  const double tolerance[2] = {0.5 * 0.000715669967802481 + 1e-6,
                               0.5 * 0.000729708696381976 + 1e-6};
  double worst[2] = {0, 0};
  for (int c = 0; c < 2; ++c) {
    for (int r = 0; r < g.grid().nlat; ++r) {
      // Both files run north to south; compare by latitude all the same.
      const double lat = g.grid().lat0_deg + r * g.grid().dlat_deg;
      const int rn = static_cast<int>(std::lround((lat - n.grid().lat0_deg) / n.grid().dlat_deg));
      for (int k = 0; k < g.grid().nlon; ++k) {
        const double d = std::fabs(double(g.value(0, c, r, k)) - double(n.value(0, c, rn, k)));
        worst[c] = std::max(worst[c], d);
      }
    }
    EXPECT_LE(worst[c], tolerance[c]) << "component " << c;
  }
  // Interpolated samples agree too, across the antimeridian and in either longitude convention.
  auto gd = Dataset::FromFiles({kDir + "gfs_1p00_2023060112_f000.grib2"});
  auto nd = Dataset::FromFiles({kDir + "gfs_1p00_10uv_cds_layout.nc"});
  ASSERT_TRUE(gd.ok() && nd.ok());
  const double t = g.times_hours()[0];
  for (auto [lat, lon] : {std::pair{-17.4, -149.3}, std::pair{-17.4, 210.7}, std::pair{0.3, 179.6},
                          std::pair{0.3, -180.0}, std::pair{51.2, -3.1}}) {
    WeatherSample a, b;
    ASSERT_TRUE((*gd)->weather()->Sample(lat, lon, t, TimeInterpolation::kLinear, {}, &a));
    ASSERT_TRUE((*nd)->weather()->Sample(lat, lon, t, TimeInterpolation::kLinear, {}, &b));
    EXPECT_NEAR(a.wind_u_mps, b.wind_u_mps, 0.001) << lat << "," << lon;
    EXPECT_NEAR(a.wind_v_mps, b.wind_v_mps, 0.001) << lat << "," << lon;
  }
}

// ---------------------------------------------------------------------------------------------
// The shared weather-format layer.

using ::testing::HasSubstr;
using testing_support::Constant;
using testing_support::Field;
using testing_support::Lat;
using testing_support::SmallCoords;
using testing_support::WriteFile;
using Q = WeatherQuantity;

struct UnitCase {
  Q quantity;
  const char* units;
  double factor;
};

// Every spelling the table accepts, with its factor: 1 kn = 1852 m / 3600 s = 0.514444 m/s,
// 1 km/h = 1 / 3.6 m/s, 1 ft = 0.3048 m, 1 rad = 180 / pi degrees.
const UnitCase kUnits[] = {
    {Q::kSpeed, "m s-1", 1},
    {Q::kSpeed, "m/s", 1},
    {Q::kSpeed, "m s**-1", 1},
    {Q::kSpeed, "m s**(-1)", 1},
    {Q::kSpeed, "m s^-1", 1},
    {Q::kSpeed, "m.s-1", 1},
    {Q::kSpeed, "m.s**-1", 1},
    {Q::kSpeed, "ms-1", 1},
    {Q::kSpeed, "m sec-1", 1},
    {Q::kSpeed, "m/sec", 1},
    {Q::kSpeed, "meter/sec", 1},
    {Q::kSpeed, "meters/sec", 1},
    {Q::kSpeed, "metre/sec", 1},
    {Q::kSpeed, "metres/sec", 1},
    {Q::kSpeed, "meter second-1", 1},
    {Q::kSpeed, "meters second-1", 1},
    {Q::kSpeed, "metre second-1", 1},
    {Q::kSpeed, "metres second-1", 1},
    {Q::kSpeed, "meter/second", 1},
    {Q::kSpeed, "meters/second", 1},
    {Q::kSpeed, "metre/second", 1},
    {Q::kSpeed, "metres/second", 1},
    {Q::kSpeed, "meters per second", 1},
    {Q::kSpeed, "metres per second", 1},
    {Q::kSpeed, "knots", 0.5144444444444445},
    {Q::kSpeed, "knot", 0.5144444444444445},
    {Q::kSpeed, "kt", 0.5144444444444445},
    {Q::kSpeed, "kts", 0.5144444444444445},
    {Q::kSpeed, "kn", 0.5144444444444445},
    {Q::kSpeed, "km h**-1", 0.2777777777777778},
    {Q::kSpeed, "km/h", 0.2777777777777778},
    {Q::kSpeed, "km h-1", 0.2777777777777778},
    {Q::kSpeed, "kph", 0.2777777777777778},
    {Q::kSpeed, "cm s-1", 0.01},
    {Q::kSpeed, "cm/s", 0.01},
    {Q::kSpeed, "cm s**-1", 0.01},
    {Q::kSpeed, "cm s^-1", 0.01},
    {Q::kSpeed, "cm.s-1", 0.01},
    {Q::kSpeed, "cm sec-1", 0.01},
    {Q::kSpeed, "cm/sec", 0.01},
    {Q::kSpeed, "centimeter/second", 0.01},
    {Q::kSpeed, "centimeters/second", 0.01},
    {Q::kSpeed, "centimetre/second", 0.01},
    {Q::kSpeed, "centimetres/second", 0.01},
    {Q::kSpeed, "centimeters per second", 0.01},
    {Q::kSpeed, "centimetres per second", 0.01},
    {Q::kLength, "m", 1},
    {Q::kLength, "meter", 1},
    {Q::kLength, "meters", 1},
    {Q::kLength, "metre", 1},
    {Q::kLength, "metres", 1},
    {Q::kLength, "cm", 0.01},
    {Q::kLength, "ft", 0.3048},
    {Q::kLength, "feet", 0.3048},
    {Q::kLength, "foot", 0.3048},
    {Q::kDirection, "degree", 1},
    {Q::kDirection, "degrees", 1},
    {Q::kDirection, "deg", 1},
    {Q::kDirection, "degree_true", 1},
    {Q::kDirection, "degrees_true", 1},
    {Q::kDirection, "degree true", 1},
    {Q::kDirection, "degrees true", 1},
    {Q::kDirection, "deg true", 1},
    {Q::kDirection, "\xc2\xb0", 1},
    {Q::kDirection, "radian", 57.29577951308232},
    {Q::kDirection, "radians", 57.29577951308232},
    {Q::kDirection, "rad", 57.29577951308232},
};

TEST(WeatherUnits, EverySpellingOfEveryUnitConvertsByItsFactor) {
  for (const UnitCase& c : kUnits) {
    const std::optional<double> f = WeatherUnitFactor(c.quantity, c.units);
    ASSERT_TRUE(f.has_value()) << c.units;
    EXPECT_NEAR(*f, c.factor, 1e-15 * c.factor) << c.units;
    StatusOr<double> g = WeatherUnitFactorOrError(c.quantity, c.units);
    ASSERT_TRUE(g.ok()) << c.units << ": " << g.status();
    EXPECT_EQ(*g, *f) << c.units;
  }
}

TEST(WeatherUnits, CaseAndBlanksDoNotMatter) {
  EXPECT_EQ(NormalizedUnit("  M \t S-1 "), "m s-1");
  EXPECT_EQ(WeatherUnitFactor(Q::kSpeed, " Knots\t"), WeatherUnitFactor(Q::kSpeed, "knots"));
  EXPECT_EQ(WeatherUnitFactor(Q::kSpeed, "KM  H**-1"), WeatherUnitFactor(Q::kSpeed, "km/h"));
  EXPECT_EQ(WeatherUnitFactor(Q::kDirection, "Degree true"), 1.0);
  EXPECT_EQ(WeatherUnitFactor(Q::kLength, "FT"), 0.3048);
}

TEST(WeatherUnits, UnknownUnitsAndUnitsOfAnotherQuantityAreRefusedNamingWhatIsAccepted) {
  EXPECT_FALSE(WeatherUnitFactor(Q::kSpeed, "furlongs per fortnight").has_value());
  EXPECT_FALSE(WeatherUnitFactor(Q::kSpeed, "").has_value());
  EXPECT_FALSE(WeatherUnitFactor(Q::kLength, "m s-1").has_value());  // a speed is not a height
  EXPECT_FALSE(WeatherUnitFactor(Q::kDirection, "m").has_value());
  EXPECT_FALSE(WeatherUnitFactor(Q::kSpeed, "degrees").has_value());
  const StatusOr<double> bad = WeatherUnitFactorOrError(Q::kLength, "fathoms");
  ASSERT_FALSE(bad.ok());
  EXPECT_EQ(bad.status().code(), absl::StatusCode::kInvalidArgument);
  EXPECT_THAT(bad.status().message(), HasSubstr("'fathoms'"));
  EXPECT_THAT(bad.status().message(), HasSubstr("length"));
  EXPECT_THAT(bad.status().message(), HasSubstr(AcceptedWeatherUnits(Q::kLength)));
}

// The units the GRIB reader alone accepted before the table was shared (km/h, ft, radians) read
// through the NetCDF reader: 36 km/h = 10 m/s, 10 ft = 3.048 m, pi/2 rad = 90 degrees.
TEST(WeatherUnits, TheNetcdfReaderTakesKmPerHourFeetAndRadians) {
  testing_support::ScopedTempDir dir;
  const std::string path = dir.File("grib_units.nc");
  WriteFile(path, SmallCoords(),
            {Field("u10", "km/h", Constant(36)), Field("v10", "km h-1", Constant(-18)),
             Field("swh", "ft", Constant(10)), Field("mwd", "radians", Constant(kPi / 2))});
  StatusOr<WeatherFileContents> c = ReadNetcdfFile(path);
  ASSERT_TRUE(c.ok()) << c.status();
  ASSERT_TRUE(c->fields.wind.has_value());
  ASSERT_TRUE(c->fields.waves.has_value());
  EXPECT_NEAR(c->fields.wind->value(1, 0, 2, 3), 10.0, 1e-5);
  EXPECT_NEAR(c->fields.wind->value(1, 1, 2, 3), -5.0, 1e-5);
  EXPECT_NEAR(c->fields.waves->value(0, 0, 1, 1), 3.048, 1e-5);
  EXPECT_NEAR(c->fields.waves->value(0, 1, 1, 1), 90.0, 1e-4);
}

TEST(CivilDates, DaysFromCivilAgreesWithTheCalendar) {
  EXPECT_EQ(DaysFromCivil(1970, 1, 1), 0);
  EXPECT_EQ(DaysFromCivil(1969, 12, 31), -1);
  EXPECT_EQ(DaysFromCivil(1970, 3, 1), 59);      // 31 + 28
  EXPECT_EQ(DaysFromCivil(1972, 3, 1), 790);     // 365 + 365 + 31 + 29 (1972 is leap)
  EXPECT_EQ(DaysFromCivil(2000, 1, 1), 10957);   // 30 years, 7 of them leap: 30 * 365 + 7
  EXPECT_EQ(DaysFromCivil(1900, 1, 1), -25567);  // 70 years, 17 leap (1900 is not)
  EXPECT_EQ(DaysFromCivil(2000, 3, 1) - DaysFromCivil(2000, 2, 28), 2);  // 2000 is leap
  EXPECT_EQ(DaysFromCivil(2100, 3, 1) - DaysFromCivil(2100, 2, 28), 1);  // 2100 is not
}

TEST(CfTimeUnits, UnitsReferenceTimesAndZonesAreRead) {
  StatusOr<CfTimeUnits> a = ParseCfTimeUnits("hours since 1900-01-01 00:00:0.0", "gregorian", "t");
  ASSERT_TRUE(a.ok()) << a.status();
  EXPECT_EQ(a->seconds_per_unit, 3600);
  EXPECT_EQ(a->reference_epoch_seconds, -25567.0 * 86400);
  StatusOr<CfTimeUnits> b = ParseCfTimeUnits("Days since 2000-01-01T06:30:00Z", "", "t");
  ASSERT_TRUE(b.ok()) << b.status();
  EXPECT_EQ(b->seconds_per_unit, 86400);
  EXPECT_EQ(b->reference_epoch_seconds, 10957.0 * 86400 + 6.5 * 3600);
  // 02:00 at +02:00 is midnight UTC; +0130 is 90 minutes east.
  StatusOr<CfTimeUnits> c = ParseCfTimeUnits("seconds since 1970-01-01 02:00 +02:00", "", "t");
  ASSERT_TRUE(c.ok()) << c.status();
  EXPECT_EQ(c->seconds_per_unit, 1);
  EXPECT_EQ(c->reference_epoch_seconds, 0);
  StatusOr<CfTimeUnits> d = ParseCfTimeUnits("minutes since 1970-01-02 +0130", "", "t");
  ASSERT_TRUE(d.ok()) << d.status();
  EXPECT_EQ(d->seconds_per_unit, 60);
  EXPECT_EQ(d->reference_epoch_seconds, 86400 - 5400);
  // Before 1582-10-15 only in the proleptic Gregorian calendar.
  StatusOr<CfTimeUnits> e = ParseCfTimeUnits("days since 1000-01-01", "proleptic_gregorian", "t");
  ASSERT_TRUE(e.ok()) << e.status();
  EXPECT_EQ(e->reference_epoch_seconds, double(DaysFromCivil(1000, 1, 1)) * 86400);
}

TEST(CfTimeUnits, WhatCannotBeReadIsRefusedNamingIt) {
  auto message = [](const char* units, const char* calendar) {
    StatusOr<CfTimeUnits> r = ParseCfTimeUnits(units, calendar, "time coordinate t of f.nc");
    EXPECT_FALSE(r.ok()) << units;
    EXPECT_EQ(r.status().code(), absl::StatusCode::kInvalidArgument);
    EXPECT_THAT(r.status().message(), HasSubstr("time coordinate t of f.nc"));
    return std::string(r.status().message());
  };
  EXPECT_THAT(message("hours", ""), HasSubstr("since"));
  EXPECT_THAT(message("fortnights since 2000-01-01", ""), HasSubstr("'fortnights'"));
  EXPECT_THAT(message("hours since 2000-02-30", ""), HasSubstr("'2000-02-30'"));
  EXPECT_THAT(message("hours since 2000-01-01 00:00 +15:00", ""), HasSubstr("reference time"));
  EXPECT_THAT(message("hours since 2000-01-01 noon", ""), HasSubstr("reference time"));
  EXPECT_THAT(message("days since 1000-01-01", "standard"), HasSubstr("Julian"));
  EXPECT_THAT(message("days since 2000-01-01", "noleap"), HasSubstr("'noleap'"));
}

LatLonGrid Grid(double lat0, double dlat, double lon0, double dlon) {
  return LatLonGrid{lat0, dlat, 3, lon0, dlon, 4};
}

// kSameGridTolerance = 1e-6 of the value (at least of 1 degree): at lat0 80 that is 8e-5
// degrees, for a step of 0.25 it is 1e-6 degrees.
TEST(SameGrid, AgreesWithinTheToleranceAndRefusesBeyondIt) {
  const LatLonGrid g = Grid(80, 0.25, 10, 0.25);
  EXPECT_TRUE(SameGrid(g, g));
  EXPECT_TRUE(SameGrid(g, Grid(80 + 7e-5, 0.25, 10, 0.25)));
  EXPECT_FALSE(SameGrid(g, Grid(80 + 9e-5, 0.25, 10, 0.25)));
  EXPECT_TRUE(SameGrid(g, Grid(80, 0.25 + 0.9e-6, 10, 0.25)));
  EXPECT_FALSE(SameGrid(g, Grid(80, 0.25 + 1.1e-6, 10, 0.25)));
  EXPECT_TRUE(SameGrid(g, Grid(80, 0.25, 10, 0.25 - 0.9e-6)));
  EXPECT_FALSE(SameGrid(g, Grid(80, 0.25, 10, 0.25 - 1.1e-6)));
  EXPECT_TRUE(SameGrid(g, Grid(80, 0.25, 10 + 9e-6, 0.25)));
  EXPECT_FALSE(SameGrid(g, Grid(80, 0.25, 10 + 1.1e-5, 0.25)));
  LatLonGrid more_rows = g;
  more_rows.nlat = 4;
  EXPECT_FALSE(SameGrid(g, more_rows));
  LatLonGrid more_columns = g;
  more_columns.nlon = 5;
  EXPECT_FALSE(SameGrid(g, more_columns));
}

TEST(SameGrid, OriginLongitudesAreComparedModulo360) {
  EXPECT_TRUE(SameGrid(Grid(0, 1, -180, 1), Grid(0, 1, 180, 1)));
  EXPECT_TRUE(SameGrid(Grid(0, 1, -10, 1), Grid(0, 1, 350, 1)));
  EXPECT_TRUE(SameGrid(Grid(0, 1, 359.9999999, 1), Grid(0, 1, -0.0000001, 1)));
  EXPECT_FALSE(SameGrid(Grid(0, 1, -10, 1), Grid(0, 1, 10, 1)));
}

// Through the NetCDF reader: v10 on latitudes 1e-9 degrees off u10's (two coordinate variables
// of one grid) is one field; 1e-3 degrees off is refused as before.
TEST(SameGrid, TheNetcdfReaderJoinsComponentsOnOneGridWrittenTwice) {
  testing_support::ScopedTempDir dir;
  for (const double offset : {1e-9, 1e-3}) {
    const std::string path = dir.File(offset < 1e-6 ? "same.nc" : "different.nc");
    std::vector<testing_support::Coord> coords = SmallCoords();
    coords.push_back(Lat({-10 + offset, 0 + offset, 10 + offset}, "lat_v"));
    WriteFile(path, coords,
              {Field("u10", "m s-1", Constant(1)),
               Field("v10", "m s-1", Constant(2), {"time", "lat_v", "longitude"})});
    StatusOr<WeatherFileContents> c = ReadNetcdfFile(path);
    if (offset < 1e-6) {
      ASSERT_TRUE(c.ok()) << c.status();
      ASSERT_TRUE(c->fields.wind.has_value());
      EXPECT_EQ(c->fields.wind->grid().lat0_deg, -10);  // the first component's grid
      EXPECT_NEAR(c->fields.wind->value(0, 1, 0, 0), 2.0, 1e-6);
    } else {
      ASSERT_FALSE(c.ok());
      EXPECT_THAT(c.status().message(), HasSubstr("different grids"));
    }
  }
}

}  // namespace
}  // namespace wxroute
