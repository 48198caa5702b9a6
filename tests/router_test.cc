// The façade: error bars over the grid ladder, grid caching, request validation, and grid
// convergence on the smooth synthetic field.
#include "core/router/router.h"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <cmath>
#include <vector>

#include "core/polar/polar_io.h"
#include "core/weather/gridded_weather.h"
#include "core/weather/synthetic_weather.h"

namespace wxroute {
namespace {

const LatLon kUpolu{-13.917, -171.750};
const LatLon kMoorea{-17.530, -149.830};
constexpr double k1985 = 131496.0;  // 1985-01-01T00:00Z in epoch hours

Polar Boeck() { return *ReadPolarFile(std::string(WXROUTE_DATA_DIR) + "/polars/boeck-v2.csv"); }

// The paper's case without land avoidance (its coordinates are on the islands themselves);
// LandIsAvoided below turns it on.
RouteRequest UpoluMoorea(double dn) {
  RouteRequest r;
  r.start = kUpolu;
  r.finish = kMoorea;
  r.departure_hours = k1985;
  r.dn_nm = dn;
  r.land.reset();
  return r;
}

// The synthetic field over the region of every grid from 40 nm down (its own router, so the
// grids cached by the test's router are only those the test solves on).
std::shared_ptr<const GriddedWeather> Synthetic(bool currents) {
  Router router;
  RouteRequest widest = UpoluMoorea(40);
  SyntheticWeatherSpec s;
  s.seed = 1985;
  s.region = PadBox(*router.Region(widest), 3.0);
  s.begin_hours = k1985 - 6;
  s.end_hours = k1985 + 40 * 24;
  s.currents = currents;
  return *MakeSyntheticWeather(s);
}

TEST(Router, ErrorBarOnAConstantSpeedRouteIsZero) {
  Router router;
  const Polar polar = *Polar::Create("constant", {0, 180}, {0, 40}, {6, 6, 6, 6});
  const UniformWeather wind(10, 0, std::nullopt, 0, 0);
  RouteRequest request = UpoluMoorea(10);
  request.land.reset();  // the straight course crosses no land then
  auto r = router.Solve(request, polar, wind);
  ASSERT_TRUE(r.ok()) << r.status();
  const double d = HaversineNm(kUpolu, kMoorea);
  EXPECT_NEAR(r->route.voyage_hours, d / 6, 1e-4 * d / 6);
  ASSERT_TRUE(r->error_bar.has_value());
  // The default: least squares over five grids, d_n x 1, 1.25, 1.5, 1.75, 2.
  ASSERT_EQ(r->error_bar->grids.size(), 5u);
  EXPECT_EQ(r->error_bar->estimator, ErrorEstimator::kLeastSquares);
  EXPECT_EQ(r->error_bar->grids[1].dn_nm, 12.5);
  EXPECT_EQ(r->error_bar->grids[4].dn_nm, 20);
  // Every grid holds the straight course: the grids agree to the hull table's resolution
  // (5.6e-5 relative between its 0.5 degree steps, docs/method.md) and the bar is tiny.
  for (const GridRun& g : r->error_bar->grids) {
    EXPECT_NEAR(g.voyage_hours, d / 6, 1e-4 * d / 6) << g.dn_nm;
  }
  ASSERT_TRUE(r->error_bar->least_squares.has_value());
  EXPECT_LT(r->error_bar->half_width_hours, 1e-3 * d / 6);
}

TEST(Router, ErrorBarIsTheGciOfTheLadder) {
  Router router;
  auto weather = Synthetic(true);
  // The paper's figures (the converging lattice's bar is the subject of docs/lattice.md).
  RouteRequest request = UpoluMoorea(10);
  request.lattice = Lattice::kPaper;
  request.solve.arc_model = ArcModel::kPaper;
  request.estimator = ErrorEstimator::kCelikGci;
  auto r = router.Solve(request, Boeck(), *weather);
  ASSERT_TRUE(r.ok()) << r.status();
  ASSERT_TRUE(r->route.reachable);
  const ErrorBar& bar = *r->error_bar;
  for (int g = 0; g < 3; ++g) {
    EXPECT_EQ(bar.gci.h[g], bar.grids[g].dn_nm);
    EXPECT_EQ(bar.gci.value[g], bar.grids[g].voyage_hours);
  }
  EXPECT_EQ(bar.grids[0].voyage_hours, r->route.voyage_hours);
  EXPECT_NEAR(bar.half_width_hours, bar.gci.gci_fine * r->route.voyage_hours, 1e-12);
  // Paper scale: a few hundred hours, an error bar of a fraction of a percent to a few percent.
  EXPECT_GT(r->route.voyage_hours, 150);
  EXPECT_LT(r->route.voyage_hours, 600);
  EXPECT_LT(bar.gci.gci_fine, 0.05);
  EXPECT_EQ(router.cached_grids(), 3u);
  // The waypoints' times advance and the last one is the arrival.
  const auto& w = r->route.waypoints;
  for (size_t i = 1; i < w.size(); ++i) EXPECT_GT(w[i].time_hours, w[i - 1].time_hours);
  EXPECT_NEAR(w.back().time_hours - k1985, r->route.voyage_hours, 1e-9);
  EXPECT_NEAR(w.back().position.lat_deg, kMoorea.lat_deg, 1e-12);
}

TEST(Router, GridsAreCachedAndReused) {
  Router router(4);
  const UniformWeather wind(12, 90, std::nullopt, 0, 0);
  const Polar polar = Boeck();
  auto three = [](double dn) {  // a three-grid ladder, to count the cache's entries
    RouteRequest r = UpoluMoorea(dn);
    r.estimator = ErrorEstimator::kCelikGci;
    return r;
  };
  ASSERT_TRUE(router.Solve(three(20), polar, wind).ok());
  auto first = router.Grid({kUpolu, kMoorea, 20, std::nullopt, kDefaultMaxArcs});
  ASSERT_TRUE(router.Solve(three(20), polar, wind).ok());
  auto second = router.Grid({kUpolu, kMoorea, 20, std::nullopt, kDefaultMaxArcs});
  EXPECT_EQ(first->get(), second->get());
  EXPECT_EQ(router.cached_grids(), 3u);
  ASSERT_TRUE(router.Solve(three(12), polar, wind).ok());
  EXPECT_EQ(router.cached_grids(), 4u);  // capacity 4: the least recently used went
  // The lattice is part of the key: the paper's grid at 20 nm is another grid.
  GridSpec paper{kUpolu, kMoorea, 20, std::nullopt, kDefaultMaxArcs};
  paper.lattice = Lattice::kPaper;
  auto p = router.Grid(paper);
  auto c = router.Grid({kUpolu, kMoorea, 20, std::nullopt, kDefaultMaxArcs});
  ASSERT_TRUE(p.ok() && c.ok());
  EXPECT_NE(p->get(), c->get());
  EXPECT_EQ((*p)->lattice(), Lattice::kPaper);
  EXPECT_EQ((*c)->lattice(), Lattice::kConverging);
  RouteRequest pr = UpoluMoorea(20);
  pr.lattice = Lattice::kPaper;
  pr.error_bars = false;
  auto solved = router.Solve(pr, polar, wind);
  ASSERT_TRUE(solved.ok());
  EXPECT_EQ(solved->route.stats.nodes_per_rank, (*p)->nodes_per_rank());
  EXPECT_EQ(solved->route.stats.arcs_in_grid, (*p)->arc_count());
}

TEST(Router, BadLaddersAndBudgetsFailBeforeAnySolve) {
  Router router;
  const UniformWeather wind(12, 90, std::nullopt, 0, 0);
  const Polar polar = Boeck();
  RouteRequest r = UpoluMoorea(10);
  r.estimator = ErrorEstimator::kCelikGci;  // its ladder has exactly 2 coarser grids
  r.ladder_ratios = {2.0, 1.5};
  EXPECT_THAT(router.Solve(r, polar, wind).status().message(),
              testing::HasSubstr("strictly increasing"));
  r.ladder_ratios = {0.5, 2.0};
  EXPECT_FALSE(router.Solve(r, polar, wind).ok());
  r.ladder_ratios = {1.5};
  EXPECT_THAT(router.Solve(r, polar, wind).status().message(), testing::HasSubstr("exactly 2"));
  r.estimator = ErrorEstimator::kLeastSquares;
  r.ladder_ratios = {1.5, 2.0};
  EXPECT_THAT(router.Solve(r, polar, wind).status().message(), testing::HasSubstr("3 to 15"));
  r.ladder_ratios = {1.25, 1.5, 1.75, 20.0};
  EXPECT_THAT(router.Solve(r, polar, wind).status().message(), testing::HasSubstr("at most 10"));
  r = UpoluMoorea(0.5);
  r.max_arcs = 50'000'000;
  auto over = router.Solve(r, polar, wind);
  EXPECT_EQ(over.status().code(), absl::StatusCode::kResourceExhausted);
  EXPECT_THAT(over.status().message(), testing::HasSubstr("smallest d_n that fits"));
  r = UpoluMoorea(-1);
  EXPECT_EQ(router.Solve(r, polar, wind).status().code(), absl::StatusCode::kInvalidArgument);
}

TEST(Router, LandIsAvoidedAndEndsOnLandAreMovedToTheSea) {
  Router router;
  auto weather = Synthetic(true);
  RouteRequest r = UpoluMoorea(10);
  r.land = CoastResolution::kIntermediate;
  auto result = router.Solve(r, Boeck(), *weather);
  ASSERT_TRUE(result.ok()) << result.status();
  ASSERT_TRUE(result->land.has_value());
  // The paper's Upolu and Moorea points lie on the islands at GSHHG i.
  ASSERT_TRUE(result->land->start_moved.has_value());
  ASSERT_TRUE(result->land->finish_moved.has_value());
  EXPECT_GT(result->land->start_moved->distance_nm, 0.1);
  EXPECT_LT(result->land->start_moved->distance_nm, 10);
  EXPECT_LT(result->land->finish_moved->distance_nm, 10);
  const auto& w = result->route.waypoints;
  ASSERT_TRUE(result->route.reachable);
  EXPECT_EQ(w.front().position.lat_deg, result->land->start_moved->to.lat_deg);
  EXPECT_EQ(w.back().position.lon_deg, result->land->finish_moved->to.lon_deg);
  EXPECT_GT(result->route.stats.infeasible.land, 0);
  EXPECT_GT(result->land->blocked_arcs, 0);
  // With no room to move, a start on land is refused.
  r.max_snap_nm = 0;
  auto refused = router.Solve(r, Boeck(), *weather);
  EXPECT_FALSE(refused.ok());
  EXPECT_THAT(refused.status().message(), testing::HasSubstr("is on land"));
}

// The geometry of a first request built on two threads (the hull alongside the land raster, the
// grids and their land flags two at a time) gives the same grids, flags and answers, bit for
// bit, as built on one; the grids cached are those of the moved ends only (the boxes of the
// unmoved ones size the raster without building them); a second request builds nothing.
TEST(Router, GeometryBuiltOnTwoThreadsEqualsOneThreadBitForBit) {
  auto weather = Synthetic(false);
  RouteRequest r = UpoluMoorea(20);
  r.land = CoastResolution::kIntermediate;
  Router one, two;
  const Polar polar1 = Boeck(), polar2 = Boeck();  // each builds its own hull
  r.solve.threads = 1;
  auto a = one.Solve(r, polar1, *weather);
  r.solve.threads = 2;
  auto b = two.Solve(r, polar2, *weather);
  ASSERT_TRUE(a.ok()) << a.status();
  ASSERT_TRUE(b.ok()) << b.status();
  ASSERT_TRUE(a->land && a->land->start_moved && a->land->finish_moved);
  EXPECT_EQ(one.cached_grids(), 5u);
  EXPECT_EQ(two.cached_grids(), 5u);
  for (const RouteResult* x : {&*a, &*b}) {
    EXPECT_GT(x->timings.grids_ms, 0);
    EXPECT_GT(x->timings.grid_land_ms, 0);
    EXPECT_GT(x->timings.land_mask_ms, 0);
    EXPECT_GT(x->timings.solve_ms, 0);
  }
  ASSERT_EQ(a->error_bar->grids.size(), b->error_bar->grids.size());
  for (size_t g = 0; g < a->error_bar->grids.size(); ++g) {
    EXPECT_EQ(a->error_bar->grids[g].voyage_hours, b->error_bar->grids[g].voyage_hours) << g;
    EXPECT_EQ(a->error_bar->grids[g].stats.infeasible.land,
              b->error_bar->grids[g].stats.infeasible.land)
        << g;
  }
  EXPECT_EQ(a->land->land_nodes, b->land->land_nodes);
  EXPECT_EQ(a->land->blocked_arcs, b->land->blocked_arcs);
  ASSERT_EQ(a->route.waypoints.size(), b->route.waypoints.size());
  for (size_t i = 0; i < a->route.waypoints.size(); ++i) {
    EXPECT_EQ(a->route.waypoints[i].position.lat_deg, b->route.waypoints[i].position.lat_deg);
    EXPECT_EQ(a->route.waypoints[i].position.lon_deg, b->route.waypoints[i].position.lon_deg);
    EXPECT_EQ(a->route.waypoints[i].time_hours, b->route.waypoints[i].time_hours);
  }
  // The grids themselves, node for node and entry for entry.
  for (double dn : {20.0, 25.0, 30.0, 35.0, 40.0}) {
    GridSpec spec{a->land->start_moved->to, a->land->finish_moved->to, dn, std::nullopt,
                  kDefaultMaxArcs};
    auto ga = one.Grid(spec), gb = two.Grid(spec);
    ASSERT_TRUE(ga.ok() && gb.ok());
    EXPECT_EQ(one.cached_grids(), 5u) << "grid " << dn << " was not cached";
    const RouteGrid &x = **ga, &y = **gb;
    ASSERT_EQ(x.nodes_per_rank(), y.nodes_per_rank());
    for (int k = 0; k < x.ranks(); ++k) {
      for (int j = 0; j < x.nodes_per_rank(); ++j) {
        ASSERT_EQ(x.node(k, j).lat_deg, y.node(k, j).lat_deg);
        ASSERT_EQ(x.node(k, j).lon_deg, y.node(k, j).lon_deg);
        ASSERT_EQ(x.north_offset_deg(k, j), y.north_offset_deg(k, j));
      }
    }
    for (int i = 0; i < x.nodes_per_rank(); ++i) {
      for (int q = 0; q < x.arc_width(i); ++q) {
        ASSERT_EQ(x.arc_distance_nm(i)[q], y.arc_distance_nm(i)[q]);
        ASSERT_EQ(x.arc_frame_bearing_deg(i)[q], y.arc_frame_bearing_deg(i)[q]);
      }
    }
  }
  // A second request finds every piece of geometry in the caches.
  auto again = two.Solve(r, polar2, *weather);
  ASSERT_TRUE(again.ok());
  EXPECT_EQ(again->timings.grids_ms, 0);
  EXPECT_EQ(again->timings.grid_land_ms, 0);
  EXPECT_EQ(again->timings.land_mask_ms, 0);
  EXPECT_EQ(again->route.voyage_hours, b->route.voyage_hours);
}

TEST(Convergence, DifferencesShrinkAsTheGridIsHalved) {
  // The smooth synthetic field (wind and waves, seed 1985, as in the benchmarks):
  // |V_t(d_n) - V_t(d_n / 2)| shrinks for d_n = 40, 20, 10.
  Router router;
  auto weather = Synthetic(false);
  const Polar polar = Boeck();
  std::vector<double> v;
  for (double dn : {40.0, 20.0, 10.0, 5.0}) {
    RouteRequest r = UpoluMoorea(dn);
    r.lattice = Lattice::kPaper;  // the paper's lattice converges to its own heading set
    r.error_bars = false;
    r.solve.threads = 2;
    auto s = router.Solve(r, polar, *weather);
    ASSERT_TRUE(s.ok()) << s.status();
    ASSERT_TRUE(s->route.reachable);
    v.push_back(s->route.voyage_hours);
  }
  const double d40 = std::fabs(v[0] - v[1]), d20 = std::fabs(v[1] - v[2]),
               d10 = std::fabs(v[2] - v[3]);
  EXPECT_GT(d40, d20) << v[0] << " " << v[1] << " " << v[2] << " " << v[3];
  EXPECT_GT(d20, d10) << v[0] << " " << v[1] << " " << v[2] << " " << v[3];
  EXPECT_LT(d10, 0.005 * v[3]);
}

TEST(Convergence, WithCurrentsTheFineGridsAgreeWithinAPercent) {
  // Currents make the sequence noisier (it need not shrink at every halving), but the 10 and
  // 5 nm answers stay within 1 % of each other.
  Router router;
  auto weather = Synthetic(true);
  const Polar polar = Boeck();
  double v[2];
  int i = 0;
  for (double dn : {10.0, 5.0}) {
    RouteRequest r = UpoluMoorea(dn);
    r.lattice = Lattice::kPaper;
    r.error_bars = false;
    r.solve.threads = 2;
    auto s = router.Solve(r, polar, *weather);
    ASSERT_TRUE(s.ok()) << s.status();
    v[i++] = s->route.voyage_hours;
  }
  EXPECT_LT(std::fabs(v[0] - v[1]), 0.01 * v[1]) << v[0] << " " << v[1];
}

// With threads the ladder's grids are solved side by side (one thread each): the error bar, the
// fine route's isochrones and the grids' statistics are those of the serial solve, bit for bit.
TEST(Router, LadderSolvedSideBySideEqualsSerialBitForBit) {
  auto weather = Synthetic(false);
  RouteRequest r = UpoluMoorea(20);
  r.isochrone_every_hours = 24;
  Router router;
  const Polar polar = Boeck();
  r.solve.threads = 1;
  auto serial = router.Solve(r, polar, *weather);
  r.solve.threads = 2;
  auto side_by_side = router.Solve(r, polar, *weather);
  ASSERT_TRUE(serial.ok()) << serial.status();
  ASSERT_TRUE(side_by_side.ok()) << side_by_side.status();
  ASSERT_TRUE(serial->error_bar && side_by_side->error_bar);
  EXPECT_EQ(serial->error_bar->half_width_hours, side_by_side->error_bar->half_width_hours);
  ASSERT_EQ(serial->error_bar->grids.size(), 5u);
  for (size_t g = 0; g < 5; ++g) {
    const GridRun &a = serial->error_bar->grids[g], &b = side_by_side->error_bar->grids[g];
    EXPECT_EQ(a.voyage_hours, b.voyage_hours) << g;
    EXPECT_EQ(a.stats.arcs_evaluated, b.stats.arcs_evaluated) << g;
    EXPECT_EQ(a.stats.infeasible.no_speed, b.stats.infeasible.no_speed) << g;
  }
  ASSERT_FALSE(serial->isochrones.empty());
  ASSERT_EQ(serial->isochrones.size(), side_by_side->isochrones.size());
  for (size_t i = 0; i < serial->isochrones.size(); ++i) {
    const auto &a = serial->isochrones[i].points, &b = side_by_side->isochrones[i].points;
    ASSERT_EQ(a.size(), b.size()) << i;
    for (size_t p = 0; p < a.size(); ++p) {
      EXPECT_EQ(a[p].lat_deg, b[p].lat_deg);
      EXPECT_EQ(a[p].lon_deg, b[p].lon_deg);
    }
  }
}

}  // namespace
}  // namespace wxroute
