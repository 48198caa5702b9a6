// SolveOptions::hold_weather (`--hold-weather`): the weather's last time step kept beyond the end
// of the data. Without it a route that outlasts the data has no route ("weather ends"); with it
// the route is sailed on the held weather and the answer says from when and for how long. In
// uniform held weather the voyage time is the exact one (tests/exact_reference.h).
#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <cmath>
#include <limits>
#include <string>
#include <vector>

#include "core/common/time_utc.h"
#include "core/common/units.h"
#include "core/polar/polar_io.h"
#include "core/router/router.h"
#include "core/weather/dataset.h"
#include "core/weather/gridded_weather.h"
#include "core/weather/held_weather.h"
#include "tests/exact_reference.h"
#include "tests/weather_test_support.h"

namespace wxroute {
namespace {

using ::testing::HasSubstr;

const std::string kData = WXROUTE_DATA_DIR;

using testing_support::Hours;

Polar LoadShipped(const std::string& name) {
  auto p = ReadPolarFile(kData + "/polars/" + name + ".csv");
  EXPECT_TRUE(p.ok()) << p.status();
  return *p;
}

// In the Atlantic trade winds, open water, about 150 nm west-south-west: a day of sailing on the
// one-instant GFS analysis.
RouteRequest AtlanticRequest(bool hold) {
  RouteRequest r;
  r.start = {15.5, -37.5};
  r.finish = {15.0, -40.0};
  r.departure_hours = Hours("2023-06-01T12:00Z");
  r.dn_nm = 10;
  r.land.reset();
  r.error_bars = false;
  r.solve.hold_weather = hold;
  return r;
}

TEST(HoldWeather, OneInstantAnalysisRoutesOnlyWhenHeld) {
  auto d = LoadDataset("gfs-2023-06-01", kData);
  ASSERT_TRUE(d.ok()) << d.status();
  const WeatherSource& w = *(*d)->weather();
  const Polar polar = LoadShipped("first40-orgi");
  Router router;

  auto plain = router.Solve(AtlanticRequest(false), polar, w);
  ASSERT_TRUE(plain.ok()) << plain.status();
  EXPECT_FALSE(plain->route.reachable);
  ASSERT_TRUE(plain->no_route.has_value());
  EXPECT_EQ(plain->no_route->cause, NoRouteCause::kWeatherEnds);
  EXPECT_THAT(plain->no_route->message, HasSubstr("the weather data end at 2023-06-01T12:00Z"));
  EXPECT_FALSE(plain->route.hold_weather);
  EXPECT_EQ(plain->route.held_hours, 0);

  auto held = router.Solve(AtlanticRequest(true), polar, w);
  ASSERT_TRUE(held.ok()) << held.status();
  ASSERT_TRUE(held->route.reachable);
  EXPECT_FALSE(held->no_route.has_value());
  EXPECT_TRUE(held->route.hold_weather);
  EXPECT_DOUBLE_EQ(held->route.held_from_hours, Hours("2023-06-01T12:00Z"));
  // Leaving at the analysis time, every hour of the route is sailed on held weather.
  EXPECT_GT(held->route.voyage_hours, 10);
  EXPECT_DOUBLE_EQ(held->route.held_hours, held->route.voyage_hours);
  // The conditions along the route are the analysis' own: the wind at the finish (sampled
  // there at the arrival time) is the analysis' wind at that place.
  const Waypoint& f = held->route.waypoints.back();
  WeatherSample at_analysis;
  ASSERT_TRUE(w.Sample(f.position.lat_deg, f.position.lon_deg, Hours("2023-06-01T12:00Z"),
                       TimeInterpolation::kLinear, {true, true}, &at_analysis));
  EXPECT_NEAR(f.tws_kn, std::hypot(at_analysis.wind_u_mps, at_analysis.wind_v_mps) * kKnotsPerMps,
              1e-3);

  // A departure after the data's end: OutOfRange without the flag, a route with it.
  RouteRequest later = AtlanticRequest(false);
  later.departure_hours += 6;
  auto out = router.Solve(later, polar, w);
  EXPECT_EQ(out.status().code(), absl::StatusCode::kOutOfRange);
  EXPECT_THAT(out.status().message(), HasSubstr("outside the weather's time coverage"));
  later.solve.hold_weather = true;
  auto in = router.Solve(later, polar, w);
  ASSERT_TRUE(in.ok()) << in.status();
  ASSERT_TRUE(in->route.reachable);
  EXPECT_DOUBLE_EQ(in->route.held_hours, in->route.voyage_hours);
  // Nothing changes in time once held: the same route as leaving at the analysis time.
  EXPECT_DOUBLE_EQ(in->route.voyage_hours, held->route.voyage_hours);
}

TEST(HoldWeather, HeldHoursCountOnlyTheTimeAfterTheEnd) {
  EXPECT_DOUBLE_EQ(HeldHours(10, 40, 25), 15);
  EXPECT_DOUBLE_EQ(HeldHours(10, 20, 25), 0);
  EXPECT_DOUBLE_EQ(HeldHours(30, 40, 25), 10);
  EXPECT_DOUBLE_EQ(HeldHours(10, 40, std::numeric_limits<double>::infinity()), 0);
  EXPECT_DOUBLE_EQ(HeldHours(10, std::numeric_limits<double>::infinity(), 25), 0);
}

// Each field holds at its own last step; before the first step there is still no data.
TEST(HoldWeather, EachFieldHeldAtItsOwnEnd) {
  LatLonGrid g{0, 1, 3, 0, 1, 3};
  const size_t plane = 9;
  std::vector<float> wind;
  for (int t = 0; t < 3; ++t) {  // u = t + 1, v = 0 at times 0, 1, 2 h
    for (size_t i = 0; i < plane; ++i) wind.push_back(float(t + 1));
    for (size_t i = 0; i < plane; ++i) wind.push_back(0);
  }
  auto wf = GriddedField::Create("wind", g, {0, 1, 2}, 2, wind);
  ASSERT_TRUE(wf.ok()) << wf.status();
  std::vector<float> cur;  // u = 0.5 at time 0 only, v = 0
  for (size_t i = 0; i < plane; ++i) cur.push_back(0.5f);
  for (size_t i = 0; i < plane; ++i) cur.push_back(0);
  auto cf = GriddedField::Create("cur", g, {0}, 2, cur);
  ASSERT_TRUE(cf.ok()) << cf.status();
  auto gw = GriddedWeather::Create("t", *wf, std::nullopt, *cf);
  ASSERT_TRUE(gw.ok()) << gw.status();
  const HeldWeather held(*gw);
  EXPECT_DOUBLE_EQ(held.held_from_hours(), 2);
  EXPECT_EQ(held.wind_time_coverage().begin_hours, 0);
  EXPECT_TRUE(std::isinf(held.wind_time_coverage().end_hours));
  EXPECT_THAT(held.Describe(), HasSubstr("last step held after 1970-01-01T02:00Z"));
  WeatherSample s;
  // The current ends at 0 h: unheld there is no data at 1.5 h; held, its one step is used.
  EXPECT_FALSE(gw->Sample(1, 1, 1.5, TimeInterpolation::kLinear, {true, true}, &s));
  ASSERT_TRUE(held.Sample(1, 1, 1.5, TimeInterpolation::kLinear, {true, true}, &s));
  EXPECT_DOUBLE_EQ(s.wind_u_mps, 2.5);  // the wind is still inside its data
  EXPECT_DOUBLE_EQ(s.current_u_mps, 0.5);
  ASSERT_TRUE(held.Sample(1, 1, 100, TimeInterpolation::kLinear, {true, true}, &s));
  EXPECT_DOUBLE_EQ(s.wind_u_mps, 3);
  EXPECT_FALSE(held.Sample(1, 1, -0.5, TimeInterpolation::kLinear, {true, true}, &s));
  EXPECT_FALSE(held.Sample(1, 1, std::nan(""), TimeInterpolation::kLinear, {true, true}, &s));
}

// One time step of uniform wind (a grid around the equator), held: the voyage time is the exact
// L / r(TWA) of tests/exact_reference.h, and the time the router gives on UniformWeather.
TEST(HoldWeather, UniformHeldWeatherGivesTheExactTime) {
  LatLonGrid g{-3, 0.5, 13, -142, 0.5, 33};
  const size_t plane = size_t(g.nlat) * g.nlon;
  for (const char* name : {"first40-orgi", "tongiaki"}) {
    const Polar polar = LoadShipped(name);
    const exact::Table raw{polar.twa_deg(), polar.tws_kn(), polar.speed_kn()};
    for (double twd : {0.0, 45.0, 150.0}) {
      const double tws = 12;
      double u = 0, v = 0;
      WindComponentsFromSpeedDirection(tws, twd, &u, &v);
      std::vector<float> values(plane, float(u));
      values.resize(2 * plane, float(v));
      auto wf = GriddedField::Create("uniform", g, {0}, 2, values);
      ASSERT_TRUE(wf.ok()) << wf.status();
      auto gw = GriddedWeather::Create("uniform one step", *wf, std::nullopt, std::nullopt);
      ASSERT_TRUE(gw.ok()) << gw.status();
      // The wind exactly as stored (float), for the exact answer.
      const double stored_tws = std::hypot(double(float(u)), double(float(v))) * kKnotsPerMps;

      RouteRequest r;
      r.start = {0, -140};
      r.finish = {0, -135};
      r.departure_hours = 0;
      r.dn_nm = 10;
      r.land.reset();
      r.error_bars = false;
      Router router;
      auto plain = router.Solve(r, polar, *gw);
      ASSERT_TRUE(plain.ok()) << plain.status();
      EXPECT_FALSE(plain->route.reachable) << name << " twd " << twd;
      r.solve.hold_weather = true;
      auto held = router.Solve(r, polar, *gw);
      ASSERT_TRUE(held.ok()) << held.status();
      ASSERT_TRUE(held->route.reachable) << name << " twd " << twd;

      const double twa = std::fabs(std::remainder(90.0 - twd, 360.0));  // course 090
      const double exact_h = exact::EquatorNm(r.start.lon_deg, r.finish.lon_deg) /
                             exact::HullAt(raw, stored_tws).Radius(twa);
      EXPECT_NEAR(held->route.voyage_hours, exact_h, 1e-2 * exact_h) << name << " twd " << twd;
      // The same discretisation on weather without end gives the same time.
      r.solve.hold_weather = false;
      const UniformWeather uniform(stored_tws, FromDirectionDeg(float(u), float(v)), std::nullopt,
                                   0, 0);
      auto reference = router.Solve(r, polar, uniform);
      ASSERT_TRUE(reference.ok()) << reference.status();
      EXPECT_NEAR(held->route.voyage_hours, reference->route.voyage_hours,
                  1e-9 * reference->route.voyage_hours)
          << name << " twd " << twd;
      EXPECT_DOUBLE_EQ(held->route.held_hours, held->route.voyage_hours);
    }
  }
}

}  // namespace
}  // namespace wxroute
