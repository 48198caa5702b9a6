// The embedded GFS forecast, gfs-2017-09-06-caribbean (data/weather/README.md): what it holds,
// read by wxroute, against ecCodes' own tools; and a passage of several days routed on it with
// its error bar.
//
// Every expected value was read with ecCodes' command-line tools (ecCodes 2.28.0), never with
// the reader under test (F = data/weather/gfs_1p00_2017090618_f000-f144_caribbean.grib2):
//   grib_ls -p shortName,typeOfLevel,level,step,validityDate,validityTime,Ni,Nj,
//           latitudeOfFirstGridPointInDegrees,longitudeOfFirstGridPointInDegrees,
//           latitudeOfLastGridPointInDegrees,longitudeOfLastGridPointInDegrees,jScansPositively F
//     148 messages: 49 10u and 49 10v (heightAboveGround 10), 50 prmsl; run 20170906 1800,
//     steps 0 to 144 every 3; 23 x 19 points, 17 to 35 N, 275 to 297 E, south to north
//   grib_ls -l LAT,LON,1 -F %.10g -p shortName,step -w shortName=10u/10v,step=0/3/72/144 F
//     the values at the grid points below (distance 0)
#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <cmath>
#include <string>

#include "core/common/time_utc.h"
#include "core/common/units.h"
#include "core/polar/polar_io.h"
#include "core/router/router.h"
#include "core/weather/dataset.h"
#include "tests/weather_test_support.h"

namespace wxroute {
namespace {

using ::testing::HasSubstr;

const std::string kData = WXROUTE_DATA_DIR;
constexpr const char* kId = "gfs-2017-09-06-caribbean";

using testing_support::Hours;

// Float storage: values agree with the tools to about 1e-6 relative.
constexpr double kTol = 1e-5;

TEST(GfsCaribbeanForecast, ManifestGridAndTimeAxisAsGribLsSays) {
  auto d = LoadDataset(kId, kData);
  ASSERT_TRUE(d.ok()) << d.status();
  EXPECT_EQ((*d)->manifest().id, kId);
  EXPECT_THAT((*d)->manifest().licence, HasSubstr("public domain"));
  EXPECT_THAT((*d)->manifest().attribution, HasSubstr("National Centers for Environmental"));
  ASSERT_EQ((*d)->files().size(), 1u);
  // sha256sum of the file.
  EXPECT_EQ((*d)->files()[0].sha256,
            "3a000e27a8b43d91bae15f4b7218e1c7c8215064e29fba7367379f36c51bf6ff");
  EXPECT_EQ((*d)->files()[0].format, "grib2");
  EXPECT_THAT((*d)->files()[0].fields, ::testing::ElementsAre("wind"));
  const auto summaries = (*d)->Summaries();
  ASSERT_EQ(summaries.size(), 1u);
  const FieldSummary& s = summaries[0];
  EXPECT_EQ(s.kind, "wind");
  EXPECT_EQ(s.grid.nlat, 19);
  EXPECT_EQ(s.grid.nlon, 23);
  EXPECT_DOUBLE_EQ(s.grid.lat0_deg, 17);
  EXPECT_DOUBLE_EQ(s.grid.dlat_deg, 1);  // jScansPositively = 1: south to north
  EXPECT_DOUBLE_EQ(s.grid.lon0_deg, 275);
  EXPECT_DOUBLE_EQ(s.grid.dlon_deg, 1);
  EXPECT_FALSE(s.grid.IsGlobal());
  EXPECT_EQ(s.steps, 49u);
  EXPECT_DOUBLE_EQ(s.step_hours, 3);
  EXPECT_DOUBLE_EQ(s.begin_hours, Hours("2017-09-06T18:00Z"));  // step 0
  EXPECT_DOUBLE_EQ(s.end_hours, Hours("2017-09-12T18:00Z"));    // step 144
}

TEST(GfsCaribbeanForecast, WindAtPointsAndStepsMatchesGribLs) {
  auto d = LoadDataset(kId, kData);
  ASSERT_TRUE(d.ok()) << d.status();
  const WeatherSource& w = *(*d)->weather();
  struct Case {
    double lat, lon;
    const char* valid;  // validityDate/validityTime of the step
    double u, v;
  };
  // grib_ls -l LAT,LON,1 -F %.10g -p shortName,step,validityDate,validityTime
  //         -w shortName=10u/10v,step=0/3/72/144 F
  const Case cases[] = {
      {25, 283, "2017-09-06T18:00Z", -3.095866699, 2.366213379},   // step 0
      {25, 283, "2017-09-06T21:00Z", -3.475766602, 2.866621094},   // step 3
      {25, 283, "2017-09-09T18:00Z", -21.13070068, 15.41578979},   // step 72: Irma
      {25, 283, "2017-09-12T18:00Z", 2.131704102, 2.859260254},    // step 144
      {20, 290, "2017-09-06T18:00Z", -2.995866699, -4.093786621},  // step 0
      {20, 290, "2017-09-06T21:00Z", -3.605766602, -5.833378906},  // step 3
      {20, 290, "2017-09-09T18:00Z", -8.630700684, 3.915789795},   // step 72
      {20, 290, "2017-09-12T18:00Z", -5.248295898, 1.889260254},   // step 144
      {32, 295, "2017-09-06T18:00Z", -3.535866699, 6.376213379},   // step 0
      {32, 295, "2017-09-09T18:00Z", -3.130700684, 4.215789795},   // step 72
      {32, 295, "2017-09-12T18:00Z", -7.308295898, -3.080739746},  // step 144
  };
  for (const Case& c : cases) {
    WeatherSample s;
    ASSERT_TRUE(
        w.Sample(c.lat, c.lon, Hours(c.valid), TimeInterpolation::kLinear, {true, true}, &s))
        << c.lat << " " << c.lon << " " << c.valid;
    EXPECT_NEAR(s.wind_u_mps, c.u, kTol) << c.lat << " " << c.lon << " " << c.valid;
    EXPECT_NEAR(s.wind_v_mps, c.v, kTol) << c.lat << " " << c.lon << " " << c.valid;
    // The same point written west of Greenwich.
    ASSERT_TRUE(
        w.Sample(c.lat, c.lon - 360, Hours(c.valid), TimeInterpolation::kLinear, {true, true}, &s));
    EXPECT_NEAR(s.wind_u_mps, c.u, kTol);
  }
  // Half-way between steps 0 and 3 at (25, 283), linear in time: the mean of the two grib_ls
  // values, (-3.095866699 + -3.475766602) / 2 = -3.2858166505 and (2.366213379 + 2.866621094)
  // / 2 = 2.6164172365.
  WeatherSample s;
  ASSERT_TRUE(
      w.Sample(25, 283, Hours("2017-09-06T19:30Z"), TimeInterpolation::kLinear, {true, true}, &s));
  EXPECT_NEAR(s.wind_u_mps, -3.2858166505, kTol);
  EXPECT_NEAR(s.wind_v_mps, 2.6164172365, kTol);
  // No weather after the last step (without --hold-weather) nor outside the box.
  EXPECT_FALSE(
      w.Sample(25, 283, Hours("2017-09-12T21:00Z"), TimeInterpolation::kLinear, {true, true}, &s));
  EXPECT_FALSE(w.Sample(16.5, 283, Hours("2017-09-07T00:00Z"), TimeInterpolation::kLinear,
                        {true, true}, &s));
}

// Beaufort, North Carolina -> Bermuda (the first leg of the autumn passage to the Caribbean),
// leaving at the run time on a First 40, land avoided: three and a half days on the forecast's
// changing wind, with the least-squares error bar over five grids. The README's second demo.
TEST(GfsCaribbeanForecast, PassageOfSeveralDaysRoutesWithAnErrorBar) {
  auto d = LoadDataset(kId, kData);
  ASSERT_TRUE(d.ok()) << d.status();
  const WeatherSource& w = *(*d)->weather();
  auto polar = ReadPolarFile(kData + "/polars/first40-orgi.csv");
  ASSERT_TRUE(polar.ok()) << polar.status();
  RouteRequest r;
  r.start = {34.60, -76.60};   // at sea off Cape Lookout
  r.finish = {32.40, -64.60};  // at sea off St. David's Head, Bermuda
  r.departure_hours = Hours("2017-09-06T18:00Z");
  r.dn_nm = 10;
  Router router;
  auto result = router.Solve(r, *polar, w);
  ASSERT_TRUE(result.ok()) << result.status();
  ASSERT_TRUE(result->route.reachable);
  const double hours = result->route.voyage_hours;
  EXPECT_GT(hours, 48) << "several days";
  EXPECT_LT(hours, 144) << "inside the forecast";
  EXPECT_GT(result->route.distance_nm, 600);
  EXPECT_FALSE(result->route.hold_weather);
  ASSERT_TRUE(result->error_bar.has_value());
  EXPECT_EQ(result->error_bar->grids.size(), 5u);
  for (const GridRun& g : result->error_bar->grids) EXPECT_TRUE(g.reachable) << g.dn_nm;
  EXPECT_TRUE(std::isfinite(result->error_bar->half_width_hours));
  EXPECT_GT(result->error_bar->half_width_hours, 0);
  EXPECT_LT(result->error_bar->half_width_hours, 0.05 * hours);
  ASSERT_TRUE(result->land.has_value());
  EXPECT_FALSE(result->land->start_moved.has_value());
  EXPECT_FALSE(result->land->finish_moved.has_value());
  // The route sails on the forecast's later steps: the wind reported at the finish is the
  // forecast's there at the arrival time, not the analysis' (which differs by more than 1 kn).
  const Waypoint& f = result->route.waypoints.back();
  WeatherSample at_arrival, at_departure;
  ASSERT_TRUE(w.Sample(f.position.lat_deg, f.position.lon_deg, f.time_hours,
                       TimeInterpolation::kLinear, {true, true}, &at_arrival));
  ASSERT_TRUE(w.Sample(f.position.lat_deg, f.position.lon_deg, r.departure_hours,
                       TimeInterpolation::kLinear, {true, true}, &at_departure));
  const double tws_arrival =
      std::hypot(at_arrival.wind_u_mps, at_arrival.wind_v_mps) * kKnotsPerMps;
  const double tws_departure =
      std::hypot(at_departure.wind_u_mps, at_departure.wind_v_mps) * kKnotsPerMps;
  EXPECT_NEAR(f.tws_kn, tws_arrival, 1e-6);
  EXPECT_GT(std::fabs(tws_arrival - tws_departure), 1.0);
}

}  // namespace
}  // namespace wxroute
