// Routes around real islands: every leg of a solved route is checked against the GSHHG
// coastline itself, independently of the solver's land flags.
#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <cmath>

#include "absl/strings/str_format.h"
#include "core/common/time_utc.h"
#include "core/land/coastline.h"
#include "core/polar/polar_catalog.h"
#include "core/router/router.h"
#include "core/weather/dataset.h"
#include "core/weather/gridded_weather.h"
#include "core/weather/weather_spec.h"

namespace wxroute {
namespace {

const std::string kData = WXROUTE_DATA_DIR;

void ExpectNoLegOnLand(const RouteSolution& route, const Coastline& coast) {
  ASSERT_TRUE(route.reachable);
  for (size_t i = 0; i + 1 < route.waypoints.size(); ++i) {
    const LatLon a = route.waypoints[i].position, b = route.waypoints[i + 1].position;
    EXPECT_FALSE(coast.SegmentCrossesLand(a, b))
        << "leg " << i << " (" << a.lat_deg << "," << a.lon_deg << ") -> (" << b.lat_deg << ","
        << b.lon_deg << ")";
  }
}

TEST(LandRoute, MooreaToHivaOaCrossesNoAtoll) {
  auto dataset = LoadDataset("tahiti-2000-07", kData);
  ASSERT_TRUE(dataset.ok()) << dataset.status();
  auto polar = LoadPolar("boeck-v2", kData);
  ASSERT_TRUE(polar.ok());
  Router router;
  RouteRequest r;
  r.start = {-17.53, -149.83};
  r.finish = {-9.80, -139.03};
  r.departure_hours = *ParseUtcHours("2000-07-01T00:00Z");
  r.dn_nm = 10;
  r.land = CoastResolution::kIntermediate;
  auto result = router.Solve(r, *polar, *(*dataset)->weather());
  ASSERT_TRUE(result.ok()) << result.status();
  auto coast = Coastline::Load(CoastResolution::kIntermediate, {-21, -8, -153, -136});
  ASSERT_TRUE(coast.ok()) << coast.status();
  ExpectNoLegOnLand(result->route, **coast);
  // Both ends were on the islands as given, and were moved to the sea.
  ASSERT_TRUE(result->land->start_moved.has_value());
  ASSERT_TRUE(result->land->finish_moved.has_value());
  EXPECT_LT(result->land->start_moved->distance_nm, 5);
  // Without land avoidance the same route crosses the Tuamotus' reefs or an island.
  r.land.reset();
  auto blind = router.Solve(r, *polar, *(*dataset)->weather());
  ASSERT_TRUE(blind.ok());
  int crossings = 0;
  const auto& w = blind->route.waypoints;
  for (size_t i = 0; i + 1 < w.size(); ++i) {
    crossings += (*coast)->SegmentCrossesLand(w[i].position, w[i + 1].position);
  }
  EXPECT_GT(crossings, 0) << "the land-blind route happens to miss every island: the test "
                             "above proves nothing";
}

TEST(LandRoute, AStraightLineAcrossAnIslandGoesAroundIt) {
  // West of Tongatapu to east of it along -21.15 (through the island), in a steady beam wind.
  const UniformWeather wind(12, 0, std::nullopt, 0, 0);
  auto polar = LoadPolar("boeck-v2", kData);
  Router router;
  RouteRequest r;
  r.start = {-21.15, -175.75};
  r.finish = {-21.15, -174.55};
  r.departure_hours = 0;
  r.dn_nm = 2;
  r.half_width_nm = 20;
  r.land = CoastResolution::kIntermediate;
  auto coast = Coastline::Load(CoastResolution::kIntermediate, {-22, -20, -177, -174});
  ASSERT_TRUE(coast.ok());
  ASSERT_TRUE((*coast)->SegmentCrossesLand(r.start, r.finish)) << "the straight line must cross";
  // Both lattices go round; the converging one, with headings every few degrees, hugs the
  // island (measured: 1.7 % longer than the straight line, the paper's lattice 2+ %).
  double paper_nm = 0;
  for (Lattice lattice : {Lattice::kPaper, Lattice::kConverging}) {
    r.lattice = lattice;
    auto result = router.Solve(r, *polar, wind);
    ASSERT_TRUE(result.ok()) << result.status();
    ExpectNoLegOnLand(result->route, **coast);
    EXPECT_GT(result->route.distance_nm,
              HaversineNm(r.start, r.finish) * (lattice == Lattice::kPaper ? 1.02 : 1.005));
    EXPECT_GT(result->route.stats.infeasible.land, 0);
    if (lattice == Lattice::kPaper) {
      paper_nm = result->route.distance_nm;
    } else {
      EXPECT_LT(result->route.distance_nm, paper_nm);
    }
  }
}

// ---------------------------------------------------------------------------------------------
// No-route answers say why: land at the start, the corridor closed by land, the weather ending,
// no boat speed. Each one names the cause, where the route had got to and what to change.

using ::testing::HasSubstr;

RouteRequest Across(double dn, double half_width_nm) {
  // Along -21.15 from west of Tongatapu to east of it, straight through the island.
  RouteRequest r;
  r.start = {-21.15, -175.75};
  r.finish = {-21.15, -174.55};
  r.departure_hours = 0;
  r.dn_nm = dn;
  r.half_width_nm = half_width_nm;
  r.error_bars = false;
  r.lattice = Lattice::kPaper;
  r.land = CoastResolution::kIntermediate;
  r.passages = false;  // the lattice alone (with passages a spine goes round: land_passage_test)
  return r;
}

TEST(NoRoute, TheCorridorClosedByLandCountsTheArcs) {
  auto polar = LoadPolar("boeck-v2", kData);
  ASSERT_TRUE(polar.ok());
  const UniformWeather wind(12, 0, std::nullopt, 0, 0);
  Router router;
  // A corridor 2 nm wide cannot get round an island 15 nm across.
  auto result = router.Solve(Across(2, 2), *polar, wind);
  ASSERT_TRUE(result.ok()) << result.status();
  ASSERT_FALSE(result->route.reachable);
  ASSERT_TRUE(result->no_route.has_value());
  const NoRoute& n = *result->no_route;
  EXPECT_EQ(n.cause, NoRouteCause::kLandCorridor) << n.message;
  EXPECT_GT(n.last_rank, 1);
  EXPECT_LT(n.last_rank, n.ranks);
  EXPECT_GT(n.onward_land, 0);
  EXPECT_EQ(n.onward_no_speed + n.onward_no_data, 0);
  EXPECT_GT(result->route.stats.infeasible.land, 0);
  EXPECT_THAT(n.message, HasSubstr("the corridor is closed by land at rank"));
  EXPECT_THAT(n.message, HasSubstr(absl::StrFormat("%d arcs were refused for land",
                                                   result->route.stats.infeasible.land)));
  EXPECT_THAT(n.message, HasSubstr("a wider corridor"));
  // The node named is one the route reached: west of the island, at sea.
  EXPECT_LT(n.position.lon_deg, -175.0);
  auto coast = Coastline::Load(CoastResolution::kIntermediate, {-22, -20, -177, -174});
  ASSERT_TRUE(coast.ok());
  EXPECT_FALSE((*coast)->IsLand(n.position));
  // With room to go round, the same request routes.
  auto wide = router.Solve(Across(2, 20), *polar, wind);
  ASSERT_TRUE(wide.ok());
  EXPECT_TRUE(wide->route.reachable);
  EXPECT_FALSE(wide->no_route.has_value());
}

TEST(NoRoute, LandBetweenTheStartAndTheOpenSea) {
  // Nuku'alofa's harbour front, inside the reef-fringed north coast of Tongatapu: a 10-nm
  // first rank cannot be reached without crossing land from a start tucked into the lagoon
  // behind the Fanga'uta mouth.
  auto polar = LoadPolar("boeck-v2", kData);
  ASSERT_TRUE(polar.ok());
  const UniformWeather wind(12, 0, std::nullopt, 0, 0);
  Router router;
  RouteRequest r;
  r.start = {-21.17, -175.15};  // Fanga'uta lagoon (connected water: it does not move)
  r.finish = {-21.9, -175.2};   // south of the island
  r.dn_nm = 10;
  r.error_bars = false;
  r.lattice = Lattice::kPaper;
  r.land = CoastResolution::kIntermediate;
  r.passages = false;  // the lattice alone (with passages a leg gets out: land_passage_test)
  auto result = router.Solve(r, *polar, wind);
  ASSERT_TRUE(result.ok()) << result.status();
  EXPECT_FALSE(result->land->start_moved.has_value());
  ASSERT_FALSE(result->route.reachable);
  ASSERT_TRUE(result->no_route.has_value());
  EXPECT_EQ(result->no_route->cause, NoRouteCause::kLandAtStart) << result->no_route->message;
  EXPECT_EQ(result->no_route->last_rank, 0);
  EXPECT_THAT(result->no_route->message,
              HasSubstr("land lies between the start (-21.1700, -175.1500) and the open sea"));
  EXPECT_THAT(result->no_route->message, HasSubstr("a finer grid"));
}

TEST(NoRoute, TheWeatherEndsWithWhereTheRouteHadGot) {
  auto polar = LoadPolar("boeck-v2", kData);
  ASSERT_TRUE(polar.ok());
  Router router;
  RouteRequest r;
  r.start = {-17.3, -150.0};  // off Moorea
  r.finish = {-9.6, -139.3};  // off Hiva Oa, some 800 nm on
  r.departure_hours = 0;
  r.dn_nm = 20;
  r.error_bars = false;
  r.land = CoastResolution::kIntermediate;
  auto region = router.Region(r);
  ASSERT_TRUE(region.ok());
  auto weather = MakeWeatherFromSpec("synthetic:seed=3,days=1", *region, r.departure_hours);
  ASSERT_TRUE(weather.ok()) << weather.status();
  auto result = router.Solve(r, *polar, **weather);
  ASSERT_TRUE(result.ok()) << result.status();
  ASSERT_FALSE(result->route.reachable);
  ASSERT_TRUE(result->no_route.has_value());
  const NoRoute& n = *result->no_route;
  EXPECT_EQ(n.cause, NoRouteCause::kWeatherEnds) << n.message;
  EXPECT_GT(n.last_rank, 1);
  EXPECT_LT(n.last_rank, n.ranks);
  EXPECT_GT(n.time_hours, r.departure_hours);
  EXPECT_LE(n.time_hours, (*weather)->wind_time_coverage().end_hours + 24);
  EXPECT_THAT(n.message, HasSubstr("the weather data end at " +
                                   FormatUtcHours((*weather)->wind_time_coverage().end_hours)));
  EXPECT_THAT(n.message,
              HasSubstr(absl::StrFormat("had got only to rank %d of %d", n.last_rank, n.ranks)));
  EXPECT_THAT(n.message, HasSubstr("earlier departure"));
}

TEST(NoRoute, NoBoatSpeedInACalm) {
  auto polar = LoadPolar("boeck-v2", kData);
  ASSERT_TRUE(polar.ok());
  const UniformWeather calm(0, 0, std::nullopt, 0, 0);
  Router router;
  RouteRequest r = Across(5, 20);
  r.land.reset();  // no land: the calm alone
  auto result = router.Solve(r, *polar, calm);
  ASSERT_TRUE(result.ok()) << result.status();
  ASSERT_FALSE(result->route.reachable);
  ASSERT_TRUE(result->no_route.has_value());
  EXPECT_EQ(result->no_route->cause, NoRouteCause::kNoSpeed) << result->no_route->message;
  EXPECT_EQ(result->no_route->last_rank, 0);
  EXPECT_THAT(result->no_route->message,
              HasSubstr("the boat has no speed over ground at the start"));
  EXPECT_THAT(result->no_route->message, HasSubstr("another polar"));
}

}  // namespace
}  // namespace wxroute
