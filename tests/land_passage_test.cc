// Passages between harbours on the real GSHHG i coastline (docs/land.md): departure and arrival
// legs, via points, and spines around land. Every route point and every leg of a route is
// checked at sea by an independent point-in-polygon parity test every 0.25 nm.
#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <cmath>

#include "absl/strings/str_format.h"
#include "core/common/time_utc.h"
#include "core/land/coastline.h"
#include "core/land/land_mask.h"
#include "core/land/water_path.h"
#include "core/polar/polar_catalog.h"
#include "core/router/router.h"
#include "core/weather/dataset.h"
#include "core/weather/gridded_weather.h"
#include "tests/land_parity.h"

namespace wxroute {
namespace {

using ::testing::HasSubstr;
using ::testing::Not;

const std::string kData = WXROUTE_DATA_DIR;

// Open sea inside the loaded box, for the parity test.
constexpr LatLon kOpenSea = {-12.0, -146.0};

class Passage : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    auto dataset = LoadDataset("tahiti-2000-07", kData);
    ASSERT_TRUE(dataset.ok()) << dataset.status();
    dataset_ = *dataset;
    auto polar = LoadPolar("boeck-v2", kData);
    ASSERT_TRUE(polar.ok()) << polar.status();
    polar_ = new Polar(std::move(*polar));
    auto coast = Coastline::Load(CoastResolution::kIntermediate, {-22, -7, -155, -134});
    ASSERT_TRUE(coast.ok()) << coast.status();
    coast_ = *coast;
    router_ = new Router();
  }

  static RouteRequest Demo(double dn) {
    RouteRequest r;
    r.start = {-17.53, -149.83};  // "Moorea", on the island
    r.finish = {-9.80, -139.03};  // "Hiva Oa", on the island
    r.departure_hours = *ParseUtcHours("2000-07-01T00:00Z");
    r.dn_nm = dn;
    r.land = CoastResolution::kIntermediate;
    return r;
  }

  static StatusOr<RouteResult> Solve(const RouteRequest& r) {
    return router_->Solve(r, *polar_, *dataset_->weather());
  }

  // Every waypoint and every stretch between two at sea, sampled every 0.25 nm.
  static void ExpectAtSea(const RouteSolution& route) {
    ASSERT_TRUE(route.reachable);
    const auto& w = route.waypoints;
    for (size_t i = 0; i + 1 < w.size(); ++i) {
      EXPECT_EQ(FirstLandOnArc(*coast_, kOpenSea, w[i].position, w[i + 1].position, 0.25), "")
          << "stretch " << i << " of " << w.size() - 1;
    }
  }

  static std::shared_ptr<const Dataset> dataset_;
  static Polar* polar_;
  static std::shared_ptr<const Coastline> coast_;
  static Router* router_;
};

std::shared_ptr<const Dataset> Passage::dataset_;
Polar* Passage::polar_ = nullptr;
std::shared_ptr<const Coastline> Passage::coast_;
Router* Passage::router_ = nullptr;

// Every end of the ladder's lattice solves; the error bar is finite.
void ExpectBar(const RouteResult& result) {
  ASSERT_TRUE(result.route.reachable)
      << (result.no_route ? result.no_route->message : std::string("no message"));
  ASSERT_TRUE(result.error_bar.has_value());
  for (const GridRun& g : result.error_bar->grids) {
    EXPECT_TRUE(g.reachable) << "grid d_n " << g.dn_nm;
  }
  EXPECT_TRUE(std::isfinite(result.error_bar->half_width_hours)) << result.error_bar->verdict;
}

// The demo's route (Moorea -> Hiva Oa, both given on land) at every d_n of the issue.
TEST_F(Passage, TheDemoRoutesWithAnErrorBarAtDn10To40) {
  for (double dn : {10.0, 20.0, 30.0, 40.0}) {
    SCOPED_TRACE(dn);
    auto result = Solve(Demo(dn));
    ASSERT_TRUE(result.ok()) << result.status();
    ExpectBar(*result);
    ExpectAtSea(result->route);
  }
}

// Papeete's harbour front (north-west Tahiti, inside the reef) to Teahupoo (south-west Tahiti
// Iti): the lattice alone finds no way out of the harbour; the legs take the route out to the
// lattice and in again, and each grid of the ladder has its own.
TEST_F(Passage, LegsTakeAHarbourOutToTheLattice) {
  double dep_nm_coarse = 0;
  for (double dn : {10.0, 5.0}) {
    SCOPED_TRACE(dn);
    RouteRequest r = Demo(dn);
    r.start = {-17.535, -149.57};
    r.finish = {-17.85, -149.27};
    r.passages = false;
    auto plain = Solve(r);
    ASSERT_TRUE(plain.ok()) << plain.status();
    ASSERT_FALSE(plain->route.reachable);
    ASSERT_TRUE(plain->no_route.has_value());
    EXPECT_EQ(plain->no_route->cause, NoRouteCause::kLandAtStart) << plain->no_route->message;
    r.passages = true;
    auto result = Solve(r);
    ASSERT_TRUE(result.ok()) << result.status();
    ExpectBar(*result);
    EXPECT_FALSE(result->no_route.has_value());
    ExpectAtSea(result->route);
    const auto& p = result->passage;
    ASSERT_TRUE(p.departure_leg.has_value());
    ASSERT_TRUE(p.arrival_leg.has_value());
    EXPECT_TRUE(p.spine.empty());
    EXPECT_TRUE(p.via.empty());
    // The legs start and end at the harbours (as moved to connected water).
    const auto& w = result->route.waypoints;
    EXPECT_EQ(p.departure_leg->points.front().lat_deg, w.front().position.lat_deg);
    EXPECT_EQ(p.arrival_leg->points.back().lat_deg, w.back().position.lat_deg);
    EXPECT_EQ(w.front().part, PathPart::kDepartureLeg);
    EXPECT_EQ(w.back().part, PathPart::kArrivalLeg);
    // The waypoints go departure leg, lattice, arrival leg; the legs' hours are in the voyage.
    int phase = 0;
    double dep_hours = 0, arr_hours = 0;
    for (size_t i = 0; i < w.size(); ++i) {
      const int part = w[i].part == PathPart::kDepartureLeg ? 0
                       : w[i].part == PathPart::kLattice    ? 1
                                                            : 2;
      EXPECT_GE(part, phase) << "waypoint " << i;
      phase = std::max(phase, part);
      if (i + 1 < w.size()) {
        const double h = w[i + 1].time_hours - w[i].time_hours;
        EXPECT_GT(h, 0);
        if (w[i].part == PathPart::kDepartureLeg) dep_hours += h;
        if (w[i].part == PathPart::kArrivalLeg) arr_hours += h;
      }
    }
    EXPECT_NEAR(dep_hours, p.departure_leg->hours, 1e-9);
    EXPECT_NEAR(arr_hours, p.arrival_leg->hours, 1e-9);
    EXPECT_NEAR(w.back().time_hours - w.front().time_hours, result->route.voyage_hours, 1e-9);
    EXPECT_GT(p.departure_leg->distance_nm, 0.5);
    // The leg refines with the grid: it sails out to a clearance of a share of the rank spacing.
    if (dn == 10.0) {
      dep_nm_coarse = p.departure_leg->distance_nm;
    } else {
      EXPECT_LT(p.departure_leg->distance_nm, dep_nm_coarse);
    }
  }
}

// West of Tahiti to east of it along -17.65, through the island, in a corridor 4 nm wide: the
// lattice alone finds the corridor closed; a spine of via points takes the route round.
TEST_F(Passage, ASpineGoesRoundAnIslandThatClosesTheCorridor) {
  for (double dn : {10.0, 5.0}) {
    SCOPED_TRACE(dn);
    RouteRequest r = Demo(dn);
    r.start = {-17.65, -149.75};
    r.finish = {-17.65, -149.05};
    r.half_width_nm = 4;
    r.passages = false;
    auto plain = Solve(r);
    ASSERT_TRUE(plain.ok()) << plain.status();
    ASSERT_FALSE(plain->route.reachable);
    EXPECT_EQ(plain->no_route->cause, NoRouteCause::kLandCorridor) << plain->no_route->message;
    r.passages = true;
    auto result = Solve(r);
    ASSERT_TRUE(result.ok()) << result.status();
    ExpectBar(*result);
    ExpectAtSea(result->route);
    ASSERT_FALSE(result->passage.spine.empty());
    // The spine's points are sailed through, at sea and off the coast.
    for (const LatLon& v : result->passage.spine) {
      bool through = false;
      for (const Waypoint& w : result->route.waypoints) {
        through |= w.position.lat_deg == v.lat_deg && w.position.lon_deg == v.lon_deg;
      }
      EXPECT_TRUE(through) << v.lat_deg << "," << v.lon_deg;
      EXPECT_GT(coast_->DistanceToCoastNm(v, 5), 1.0);
    }
  }
}

// Papeete's harbour (north-west Tahiti) to Tautira (east of Tahiti Iti): round the island,
// "no route" for the lattice alone at d_n 10 and 5.
TEST_F(Passage, AHarbourToTheFarSideOfTahitiRoutes) {
  for (double dn : {10.0, 5.0}) {
    SCOPED_TRACE(dn);
    RouteRequest r = Demo(dn);
    r.start = {-17.535, -149.57};
    r.finish = {-17.75, -149.15};
    r.passages = false;
    auto plain = Solve(r);
    ASSERT_TRUE(plain.ok()) << plain.status();
    ASSERT_FALSE(plain->route.reachable);
    r.passages = true;
    auto result = Solve(r);
    ASSERT_TRUE(result.ok()) << result.status();
    ExpectBar(*result);
    ExpectAtSea(result->route);
  }
}

// Round Tahiti north or south: a via point on the side the route does not take forces it there.
TEST_F(Passage, AViaPointForcesTheSideOfAnIsland) {
  RouteRequest r = Demo(5);
  r.start = {-17.65, -149.75};
  r.finish = {-17.65, -149.05};
  auto free = Solve(r);
  ASSERT_TRUE(free.ok()) << free.status();
  ExpectBar(*free);
  ExpectAtSea(free->route);
  double lat_sum = 0;
  for (const Waypoint& w : free->route.waypoints) lat_sum += w.position.lat_deg;
  const bool went_north = lat_sum / free->route.waypoints.size() > -17.65;
  // North of Point Venus, or south of the isthmus of Taravao.
  const LatLon other_side = went_north ? LatLon{-17.95, -149.40} : LatLon{-17.40, -149.45};
  r.via = {other_side};
  auto forced = Solve(r);
  ASSERT_TRUE(forced.ok()) << forced.status();
  ExpectBar(*forced);
  ExpectAtSea(forced->route);
  ASSERT_EQ(forced->passage.via.size(), 1u);
  bool through = false;
  for (const Waypoint& w : forced->route.waypoints) {
    through |= HaversineNm(w.position, forced->passage.via[0]) < 1e-9;
  }
  EXPECT_TRUE(through);
  EXPECT_GT(forced->route.voyage_hours, free->route.voyage_hours);
  printf("free %.4f +- %.4f (%s), forced %.4f +- %.4f\n", free->route.voyage_hours,
         free->error_bar->half_width_hours, went_north ? "north" : "south",
         forced->route.voyage_hours, forced->error_bar->half_width_hours);
}

// A via point on the route the lattice takes anyway changes its time by less than the error bar
// of the route through it (measured: 208.38 h +- 1.01 h free, 210.90 h +- 14.2 h through the
// middle waypoint: the two segments' coarse grids are further off than the one lattice's).
TEST_F(Passage, AViaPointOnTheOptimalRouteChangesLittle) {
  RouteRequest r = Demo(10);
  auto free = Solve(r);
  ASSERT_TRUE(free.ok()) << free.status();
  ExpectBar(*free);
  const auto& w = free->route.waypoints;
  r.via = {w[w.size() / 2].position};
  auto through = Solve(r);
  ASSERT_TRUE(through.ok()) << through.status();
  ExpectBar(*through);
  ExpectAtSea(through->route);
  printf("free %.4f +- %.4f, through %.4f +- %.4f\n", free->route.voyage_hours,
         free->error_bar->half_width_hours, through->route.voyage_hours,
         through->error_bar->half_width_hours);
  EXPECT_LT(std::fabs(through->route.voyage_hours - free->route.voyage_hours),
            through->error_bar->half_width_hours);
}

// A harbour route that needs legs and cannot be sailed still names the right cause. The weather
// data end an hour after departure from Papeete's harbour (where the lattice alone cannot get
// out): the answer is weather_ends, not land, whether the weather ends on the leg or after it.
TEST_F(Passage, WeatherEndingOnAHarbourRouteIsNamed) {
  const double end = dataset_->weather()->wind_time_coverage().end_hours;
  for (double before_end : {0.25, 1.0, 3.0}) {
    SCOPED_TRACE(before_end);
    RouteRequest r = Demo(10);
    r.start = {-17.535, -149.57};
    r.finish = {-17.85, -149.27};
    r.departure_hours = end - before_end;
    auto result = Solve(r);
    ASSERT_TRUE(result.ok()) << result.status();
    ASSERT_FALSE(result->route.reachable);
    ASSERT_TRUE(result->no_route.has_value());
    EXPECT_EQ(result->no_route->cause, NoRouteCause::kWeatherEnds) << result->no_route->message;
    EXPECT_THAT(result->no_route->message,
                HasSubstr("the weather data end at " + FormatUtcHours(end)));
    EXPECT_FALSE(std::isfinite(result->error_bar->half_width_hours));
  }
}

// A start in a lagoon closed off from the sea (Kiritimati's inland lagoon, GSHHG i) that may not
// move far enough to leave it: an error naming the start and the enclosed water, before any leg
// or spine is tried; with room to move, it moves out and routes.
TEST(ClosedWater, AStartInAClosedLagoonIsNamed) {
  auto polar = LoadPolar("boeck-v2", kData);
  ASSERT_TRUE(polar.ok()) << polar.status();
  const UniformWeather wind(12, 90, std::nullopt, 0, 0);
  Router router;
  RouteRequest r;
  r.start = {1.8783, -157.3983};  // in the lagoon
  r.finish = {2.3, -157.9};       // at sea north-west of the atoll
  r.dn_nm = 10;
  r.land = CoastResolution::kIntermediate;
  r.max_snap_nm = 0.2;
  auto refused = router.Solve(r, *polar, wind);
  ASSERT_FALSE(refused.ok());
  EXPECT_EQ(refused.status().code(), absl::StatusCode::kFailedPrecondition);
  EXPECT_THAT(refused.status().message(), HasSubstr("the start: "));
  EXPECT_THAT(refused.status().message(), HasSubstr("(1.8783, -157.3983) is in enclosed water"));
  r.max_snap_nm = 10;
  auto moved = router.Solve(r, *polar, wind);
  ASSERT_TRUE(moved.ok()) << moved.status();
  ASSERT_TRUE(moved->land->start_moved.has_value());
  EXPECT_EQ(moved->land->start_moved->reason, SnapReason::kEnclosedWater);
  EXPECT_TRUE(moved->route.reachable)
      << (moved->no_route ? moved->no_route->message : std::string("no message"));
}

// Port Vila's harbour point as the router snaps it for d_n 20 (tests/data/harbours): a channel
// whose neighbours 0.05 nm away are land in all but one direction. The water search's 8
// directions cannot leave it at any step; joined to the nodes within reach by land-free arcs,
// it gets out to open water, and the path stays at sea.
TEST(WaterSearch, AnOriginInACreekGetsOutWithReach) {
  if (!FindGshhgFile(CoastResolution::kIntermediate).ok()) {
    GTEST_SKIP() << "GSHHG i not installed (Debian package gmt-gshhg-low, scripts/setup.sh)";
  }
  auto mask = LandMask::Build(CoastResolution::kIntermediate, {-18.5, -15, 166.5, 169});
  ASSERT_TRUE(mask.ok()) << mask.status();
  const LatLon creek{-17.74394, 168.32324}, luganville{-15.512, 167.176};
  ASSERT_FALSE((*mask)->IsLand(creek));
  for (double step : {0.25, 0.05}) {
    WaterSearchOptions options;
    options.stop_clearance_nm = 1;
    auto shut = WaterSearch::Run(**mask, creek, 10, step, options);
    ASSERT_TRUE(shut.ok()) << shut.status();
    EXPECT_EQ(shut->nodes_settled(), 1) << step;
    EXPECT_FALSE(shut->PathOut(1, luganville).has_value());
    options.origin_reach_nm = 20 * step;
    auto out = WaterSearch::Run(**mask, creek, 10, step, options);
    ASSERT_TRUE(out.ok()) << out.status();
    EXPECT_GT(out->nodes_settled(), 1000) << step;
    auto path = out->PathOut(1, luganville);
    ASSERT_TRUE(path.has_value()) << step;
    EXPECT_EQ(path->front().lat_deg, creek.lat_deg);
    EXPECT_GE((*mask)->ClearanceNm(path->back()), 1);
    const LatLon sea{-17.9, 168.0};
    ASSERT_FALSE((*mask)->IsLand(sea));
    for (size_t i = 0; i + 1 < path->size(); ++i) {
      EXPECT_EQ(FirstLandOnArc((*mask)->coastline(), sea, (*path)[i], (*path)[i + 1], 0.05), "")
          << "step " << step << ", stretch " << i;
    }
  }
}

// The legs and spines come from the router's cache on a repeated solve, and the answer is the
// same bit for bit (Port Vila -> Luganville at d_n 20 goes through a spine from the creek above).
TEST(WaterPathCache, ARepeatedSolveGivesTheSameRoute) {
  if (!FindGshhgFile(CoastResolution::kIntermediate).ok()) {
    GTEST_SKIP() << "GSHHG i not installed (Debian package gmt-gshhg-low, scripts/setup.sh)";
  }
  auto polar = LoadPolar("boeck-v2", kData);
  ASSERT_TRUE(polar.ok()) << polar.status();
  RouteRequest r;
  r.start = {-17.734, 168.322};
  r.finish = {-15.512, 167.176};
  r.dn_nm = 20;
  r.land = CoastResolution::kIntermediate;
  const UniformWeather wind(12, Wrap360(InitialBearingDeg(r.start, r.finish) + 90), std::nullopt, 0,
                            0);
  Router router;
  auto first = router.Solve(r, *polar, wind);
  ASSERT_TRUE(first.ok()) << first.status();
  ExpectBar(*first);
  EXPECT_FALSE(first->passage.spine.empty());
  auto again = router.Solve(r, *polar, wind);
  ASSERT_TRUE(again.ok()) << again.status();
  EXPECT_EQ(again->route.voyage_hours, first->route.voyage_hours);
  ASSERT_EQ(again->route.waypoints.size(), first->route.waypoints.size());
  for (size_t i = 0; i < first->route.waypoints.size(); ++i) {
    EXPECT_EQ(again->route.waypoints[i].position.lat_deg,
              first->route.waypoints[i].position.lat_deg);
    EXPECT_EQ(again->route.waypoints[i].position.lon_deg,
              first->route.waypoints[i].position.lon_deg);
  }
  EXPECT_EQ(again->error_bar->half_width_hours, first->error_bar->half_width_hours);
  // A fresh router (nothing cached) gives the same answer too.
  Router fresh;
  auto cold = fresh.Solve(r, *polar, wind);
  ASSERT_TRUE(cold.ok()) << cold.status();
  EXPECT_EQ(cold->route.voyage_hours, first->route.voyage_hours);
}

// Bad via input is refused before any work, naming the point and what is allowed; the plan
// counts every segment's arcs.
TEST(ViaPoints, BadInputIsRefused) {
  RouteRequest r;
  r.start = {-17.3, -149.9};
  r.finish = {-9.9, -139.1};
  r.departure_hours = *ParseUtcHours("2000-07-01T00:00Z");
  auto refused = [&](std::vector<LatLon> via, const std::string& text) {
    RouteRequest q = r;
    q.via = std::move(via);
    auto plan = Router::Plan(q);
    ASSERT_FALSE(plan.ok()) << text;
    EXPECT_EQ(plan.status().code(), absl::StatusCode::kInvalidArgument) << plan.status();
    EXPECT_THAT(plan.status().message(), HasSubstr(text));
  };
  refused(std::vector<LatLon>(17, LatLon{-15, -145}), "17 via points given; at most 16");
  refused({{-15, -145}, {std::nan(""), -145}}, "via[1] position");
  refused({{91, -145}}, "via[0] latitude 91 is out of range");
  refused({{-15, -145}, {-15, 400}}, "via[1] longitude 400 is out of range");
  refused({{-15, -145}, {-15.0005, -145}}, "via[1] (-15.0005, -145) is within 0.1 nm of via[0]");
  refused({{-17.3005, -149.9}}, "via[0] (-17.3005, -149.9) is within 0.1 nm of the start");
  refused({{-9.9005, -139.1}}, "the finish is within 0.1 nm of the last via point via[0]");
  // Every segment counts against the budget.
  RouteRequest q = r;
  q.error_bars = false;
  auto one = Router::Plan(q);
  ASSERT_TRUE(one.ok()) << one.status();
  q.via = {{-15, -145}};
  auto two = Router::Plan(q);
  ASSERT_TRUE(two.ok()) << two.status();
  EXPECT_GT(two->total_arcs, 0);
  q.max_arcs = std::max<int64_t>(two->total_arcs - 1, one->total_arcs);
  if (q.max_arcs < two->total_arcs) {
    auto over = Router::Plan(q);
    ASSERT_FALSE(over.ok());
    EXPECT_THAT(over.status().message(), HasSubstr("segments through the via points"));
  }
}

// A via segment too short for the ladder's coarsest grid to have kMinSegmentRanks ranks on it is
// planned (and solved) at every grid's d_n times one factor that gives the coarsest grid that
// many: the ladder's ratios stay, and the plan counts the scaled lattice's arcs.
TEST(ViaPoints, AShortSegmentIsPlannedAtAScaledSpacing) {
  RouteRequest r;
  r.start = {-17.3, -149.9};
  r.via = {{-17.3, -149.8}};  // 5.7 nm on
  r.finish = {-16.0, -148.0};
  r.departure_hours = *ParseUtcHours("2000-07-01T00:00Z");
  r.dn_nm = 10;  // ladder 10, 12.5, 15, 17.5, 20 nm
  auto plan = Router::Plan(r);
  ASSERT_TRUE(plan.ok()) << plan.status();
  ASSERT_EQ(plan->grids.size(), 5u);
  auto segment = [&](const LatLon& a, const LatLon& b, double dn) {
    GridSpec s;
    s.start = a;
    s.finish = b;
    s.dn_nm = dn;
    auto p = RouteGrid::Plan(s);
    EXPECT_TRUE(p.ok()) << p.status();
    return p.ok() ? *p : GridPlan{};
  };
  const double length = segment(r.start, r.via[0], 10).route_nm;
  ASSERT_LT(length, 3.5 * 20);
  const double scale = length / kMinSegmentRanks / 20;  // the coarsest grid gets 4 ranks
  std::vector<int> ranks;
  for (size_t g = 0; g < plan->grids.size(); ++g) {
    const double dn = plan->grids_nm[g];
    const GridPlan first = segment(r.start, r.via[0], dn * scale);
    const GridPlan second = segment(r.via[0], r.finish, dn);  // long: not scaled
    EXPECT_EQ(plan->grids[g].arcs, first.arcs + second.arcs) << "d_n " << dn;
    EXPECT_EQ(plan->grids[g].ranks, first.ranks + second.ranks) << "d_n " << dn;
    ranks.push_back(first.ranks);
  }
  EXPECT_EQ(ranks.back(), kMinSegmentRanks);
  EXPECT_EQ(ranks.front(), 2 * kMinSegmentRanks);
  // Without a chain nothing is scaled: the plain route's plan is the lattice's at d_n.
  RouteRequest plain = r;
  plain.via.clear();
  auto one = Router::Plan(plain);
  ASSERT_TRUE(one.ok()) << one.status();
  EXPECT_EQ(one->grids[0].arcs, segment(r.start, r.finish, 10).arcs);
}

// What the verdict of a chain says: a spine's bar is of the route through its fixed turning
// points; scaled segments are named; five grids that agree exactly although their lattices
// differ are not called certain. A route with no chain keeps the estimator's verdict.
TEST(ChainVerdict, SaysWhatTheBarCovers) {
  std::vector<GridRun> same, varied;
  for (double dn : {10.0, 12.5, 15.0, 17.5, 20.0}) {
    GridRun run{dn, true, 12.5, {}};
    run.stats.ranks = static_cast<int>(100 / dn);
    varied.push_back(run);
    run.stats.ranks = 7;
    same.push_back(run);
  }
  auto bar = EstimateErrorBar(varied, ErrorEstimator::kLeastSquares);
  ASSERT_TRUE(bar.ok()) << bar.status();
  EXPECT_EQ(bar->half_width_hours, 0);
  const std::string plain = bar->verdict;
  wxroute::Passage none;
  ErrorBar b = *bar;
  AddChainVerdict(none, varied, &b);
  EXPECT_EQ(b.verdict, plain);  // no chain

  wxroute::Passage spine;
  spine.spine = {{18.3, -65.2}, {18.2, -65.6}};
  spine.scaled_segments = {{0, {18.4, -64.6}, {18.3, -65.2}, 7.1, 0.0442, 0.885, 8}};
  b = *bar;
  AddChainVerdict(spine, varied, &b);
  EXPECT_THAT(b.verdict, HasSubstr(plain));
  EXPECT_THAT(b.verdict, HasSubstr("through 2 turning points the router fixed"));
  EXPECT_THAT(b.verdict, HasSubstr("not of the optimum route"));
  EXPECT_THAT(b.verdict, HasSubstr("1 short segment solved at a spacing scaled to the segment"));
  EXPECT_THAT(b.verdict, HasSubstr("segment 1 (7.1 nm) at d_n x 0.0442 = 0.885 nm, 8 ranks"));
  EXPECT_THAT(b.verdict, HasSubstr("not that the answer is certain"));

  // The same agreement on lattices with the same ranks on every grid: nothing more to say.
  b = *EstimateErrorBar(same, ErrorEstimator::kLeastSquares);
  AddChainVerdict(spine, same, &b);
  EXPECT_THAT(b.verdict, Not(HasSubstr("not that the answer is certain")));
  // Grids that differ: a bar, and no word of agreement.
  varied[2].voyage_hours = 12.6;
  b = *EstimateErrorBar(varied, ErrorEstimator::kLeastSquares);
  EXPECT_GT(b.half_width_hours, 0);
  AddChainVerdict(spine, varied, &b);
  EXPECT_THAT(b.verdict, Not(HasSubstr("not that the answer is certain")));
}

}  // namespace
}  // namespace wxroute
