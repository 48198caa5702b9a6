// Harbour to harbour on real coastlines (issue 12, "What it must reach"): the pairs of
// tests/data/harbours/pairs.csv, typed as town coordinates (many on land), each routed at d_n 10
// and 20 on GSHHG i with the Boeck canoe in a steady beam wind. Each must be reachable with a
// finite error bar, and no point of the route (every waypoint, the departure and arrival legs'
// waypoints and RouteResult::passage's leg points included, sampled every 0.25 nm along each
// segment) may lie on land by the parity check of
// tests/coast_check.h, which uses only the coastline's raw edges.
#include "tests/harbour_pairs.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <string>
#include <vector>

#include "absl/strings/str_cat.h"
#include "core/common/units.h"
#include "core/geodesy/great_circle.h"
#include "core/land/coastline.h"
#include "core/polar/polar_catalog.h"
#include "core/router/router.h"
#include "core/weather/gridded_weather.h"
#include "tests/coast_check.h"

namespace wxroute {
namespace {

const std::string kData = WXROUTE_DATA_DIR;
const std::string kPairsFile = testing_coast::HarbourPairsFile(WXROUTE_TEST_DATA_DIR);
constexpr double kSampleNm = 0.25;

using testing_coast::HarbourPair;

const std::vector<HarbourPair>& Pairs() {
  static const std::vector<HarbourPair> pairs = testing_coast::LoadHarbourPairs(kPairsFile);
  return pairs;
}

TEST(HarbourPairsFile, HoldsAtLeastTwentyPairsInTheThreeSeas) {
  const auto& pairs = Pairs();
  ASSERT_GE(pairs.size(), 20u) << kPairsFile;
  int pacific = 0, caribbean = 0, med = 0;
  for (const HarbourPair& p : pairs) {
    EXPECT_FALSE(p.region.empty()) << "malformed line for " << p.id;
    pacific += p.region == "pacific";
    caribbean += p.region == "caribbean";
    med += p.region == "mediterranean";
  }
  EXPECT_GE(pacific, 5);
  EXPECT_GE(caribbean, 5);
  EXPECT_GE(med, 5);
  EXPECT_EQ(pacific + caribbean + med, static_cast<int>(pairs.size()));
  // Every reference point is open sea (not land, 2 nm or more from any shoreline at i).
  if (!FindGshhgFile(CoastResolution::kIntermediate).ok()) return;
  for (const HarbourPair& p : pairs) {
    auto coast = Coastline::Load(
        CoastResolution::kIntermediate,
        {p.sea.lat_deg - 0.2, p.sea.lat_deg + 0.2, p.sea.lon_deg - 0.2, p.sea.lon_deg + 0.2});
    ASSERT_TRUE(coast.ok()) << coast.status();
    EXPECT_FALSE((*coast)->IsLand(p.sea)) << p.id;
    EXPECT_GT((*coast)->DistanceToCoastNm(p.sea, 3), 2) << p.id;
  }
}

// The checker itself: a path straight across Tongatapu has samples on land (about as many as
// the island is wide in 0.25-nm steps), one that goes round it has none.
TEST(HarbourPairsChecker, FindsTheLandOfAPathAcrossAnIsland) {
  if (!FindGshhgFile(CoastResolution::kIntermediate).ok()) {
    GTEST_SKIP() << "GSHHG i not installed (Debian package gmt-gshhg-low, scripts/setup.sh)";
  }
  auto coast = Coastline::Load(CoastResolution::kIntermediate, {-22, -20, -177, -174});
  ASSERT_TRUE(coast.ok()) << coast.status();
  const testing_coast::PathLandCheck check(**coast);
  const LatLon sea{-21.5, -175.5}, west{-21.15, -175.75}, east{-21.15, -174.55};
  ASSERT_TRUE((*coast)->SegmentCrossesLand(west, east));
  const auto across = check.Check(sea, {west, east}, kSampleNm);
  EXPECT_GT(across.samples, 250u);
  EXPECT_GT(across.on_land.size(), 20u);
  EXPECT_LT(across.on_land.size(), across.samples / 2);
  for (const LatLon& p : across.on_land)
    EXPECT_TRUE((*coast)->IsLand(p)) << p.lat_deg << "," << p.lon_deg;
  const std::vector<LatLon> round_path{west, {-21.6, -175.2}, {-21.6, -174.6}, east};
  for (size_t i = 0; i + 1 < round_path.size(); ++i) {
    ASSERT_FALSE((*coast)->SegmentCrossesLand(round_path[i], round_path[i + 1])) << i;
  }
  const auto round = check.Check(sea, round_path, kSampleNm);
  EXPECT_TRUE(round.on_land.empty()) << round.on_land.size();
  // A path that starts on land is caught at its first sample.
  const auto inland = check.Check(sea, {{-21.17, -175.25}, {-21.6, -175.2}}, kSampleNm);
  ASSERT_FALSE(inland.on_land.empty());
  EXPECT_EQ(inland.on_land[0].lat_deg, -21.17);
}

// Every point of the route in sailing order: the waypoints (lattice and legs).
std::vector<LatLon> RoutePoints(const RouteResult& result) {
  std::vector<LatLon> pts;
  for (const Waypoint& w : result.route.waypoints) pts.push_back(w.position);
  return pts;
}

// The departure and arrival legs' own points (RouteResult::passage), when there are legs.
std::vector<std::vector<LatLon>> LegPaths(const RouteResult& result) {
  std::vector<std::vector<LatLon>> out;
  for (const auto& leg : {result.passage.departure_leg, result.passage.arrival_leg}) {
    if (leg && !leg->points.empty()) out.push_back(leg->points);
  }
  return out;
}

BoundingBox BoxAround(const std::vector<LatLon>& pts, double pad_deg) {
  BoundingBox b{pts[0].lat_deg, pts[0].lat_deg, pts[0].lon_deg, pts[0].lon_deg};
  for (const LatLon& p : pts) {
    const double lon = pts[0].lon_deg + Wrap180(p.lon_deg - pts[0].lon_deg);
    b.lat_min_deg = std::min(b.lat_min_deg, p.lat_deg);
    b.lat_max_deg = std::max(b.lat_max_deg, p.lat_deg);
    b.lon_min_deg = std::min(b.lon_min_deg, lon);
    b.lon_max_deg = std::max(b.lon_max_deg, lon);
  }
  return {b.lat_min_deg - pad_deg, b.lat_max_deg + pad_deg, b.lon_min_deg - pad_deg,
          b.lon_max_deg + pad_deg};
}

class HarbourPairs : public ::testing::TestWithParam<HarbourPair> {};

TEST_P(HarbourPairs, RoutesAtDn10And20WithAnErrorBarAndNoPointOnLand) {
  const HarbourPair& pair = GetParam();
  ASSERT_FALSE(pair.region.empty()) << "malformed line in " << kPairsFile;
  if (!FindGshhgFile(CoastResolution::kIntermediate).ok()) {
    GTEST_SKIP() << "GSHHG i not installed (Debian package gmt-gshhg-low, scripts/setup.sh)";
  }
  auto polar = LoadPolar("boeck-v2", kData);
  ASSERT_TRUE(polar.ok()) << polar.status();
  // A steady 12-kn wind on the beam of the straight line: any pair can be sailed, and what is
  // tested is the way round the land, not the polar's no-go zone.
  const double twd = Wrap360(InitialBearingDeg(pair.from, pair.to) + 90);
  const UniformWeather wind(12, twd, std::nullopt, 0, 0);
  Router router;
  for (double dn : {10.0, 20.0}) {
    SCOPED_TRACE(
        absl::StrCat(pair.id, " (", pair.from_name, " -> ", pair.to_name, ") at d_n ", dn));
    RouteRequest r;
    r.start = pair.from;
    r.finish = pair.to;
    r.departure_hours = 0;
    r.dn_nm = dn;
    r.land = CoastResolution::kIntermediate;
    auto result = router.Solve(r, *polar, wind);
    ASSERT_TRUE(result.ok()) << result.status();
    const RouteSolution& route = result->route;
    ASSERT_TRUE(route.reachable) << (result->no_route ? result->no_route->message : "no route");
    ASSERT_TRUE(result->error_bar.has_value());
    EXPECT_TRUE(std::isfinite(result->error_bar->half_width_hours))
        << "no error bar: " << result->error_bar->verdict;
    EXPECT_GT(route.voyage_hours, 0);
    ASSERT_GE(route.waypoints.size(), 2u);
    // The route starts and ends at the towns as moved to connected water (within the snap limit).
    EXPECT_LE(HaversineNm(route.waypoints.front().position, pair.from), r.max_snap_nm + 1e-6);
    EXPECT_LE(HaversineNm(route.waypoints.back().position, pair.to), r.max_snap_nm + 1e-6);

    const std::vector<LatLon> pts = RoutePoints(*result);
    const std::vector<std::vector<LatLon>> legs = LegPaths(*result);
    std::vector<LatLon> all = pts;
    for (const auto& leg : legs) all.insert(all.end(), leg.begin(), leg.end());
    all.push_back(pair.sea);
    auto coast = Coastline::Load(CoastResolution::kIntermediate, BoxAround(all, 0.5));
    ASSERT_TRUE(coast.ok()) << coast.status();
    ASSERT_FALSE((*coast)->IsLand(pair.sea));
    ASSERT_GT((*coast)->DistanceToCoastNm(pair.sea, 3), 2)
        << "the reference point (" << pair.sea.lat_deg << ", " << pair.sea.lon_deg
        << ") must be open sea";
    const testing_coast::PathLandCheck check(**coast);
    auto found = check.Check(pair.sea, pts, kSampleNm);
    EXPECT_GT(found.samples, pts.size());
    for (const auto& leg : legs) {
      const auto on_leg = check.Check(pair.sea, leg, kSampleNm);
      found.samples += on_leg.samples;
      found.on_land.insert(found.on_land.end(), on_leg.on_land.begin(), on_leg.on_land.end());
    }
    std::string where;
    for (size_t i = 0; i < found.on_land.size() && i < 5; ++i) {
      absl::StrAppend(&where, " (", found.on_land[i].lat_deg, ", ", found.on_land[i].lon_deg, ")");
    }
    EXPECT_TRUE(found.on_land.empty())
        << found.on_land.size() << " of " << found.samples << " samples on land, first:" << where;
    int leg_waypoints = 0;
    for (const Waypoint& w : route.waypoints) leg_waypoints += w.part != PathPart::kLattice;
    std::printf(
        "%s d_n %.0f: %.2f h +- %.2f h, %.1f nm, %zu waypoints (%d on legs), %zu legs, %zu via "
        "points added round land, %zu samples checked\n",
        pair.id.c_str(), dn, route.voyage_hours, result->error_bar->half_width_hours,
        route.distance_nm, route.waypoints.size(), leg_waypoints, legs.size(),
        result->passage.spine.size(), found.samples);
  }
}

// A route through a spine whose segments are short (Road Town -> San Juan at d_n 20: the spine
// round the east end of Puerto Rico, legs of 20-30 nm that left every grid of the ladder one
// rank, so the five grids agreed to the last digit and the bar was 0). Its short segments are
// now solved at a spacing scaled to the segment, the grids' times differ, and the bar is
// nonzero and of the size of their spread; the verdict says what the bar covers and which
// segments were scaled; every point is at sea.
TEST(HarbourSpine, ShortSegmentsGiveTheLadderSomethingToRefine) {
  if (!FindGshhgFile(CoastResolution::kIntermediate).ok()) {
    GTEST_SKIP() << "GSHHG i not installed (Debian package gmt-gshhg-low, scripts/setup.sh)";
  }
  const HarbourPair* pair = nullptr;
  for (const HarbourPair& p : Pairs()) {
    if (p.id == "roadtown-sanjuan") pair = &p;
  }
  ASSERT_NE(pair, nullptr) << "roadtown-sanjuan is not in " << kPairsFile;
  auto polar = LoadPolar("boeck-v2", kData);
  ASSERT_TRUE(polar.ok()) << polar.status();
  const UniformWeather wind(12, Wrap360(InitialBearingDeg(pair->from, pair->to) + 90), std::nullopt,
                            0, 0);
  RouteRequest r;
  r.start = pair->from;
  r.finish = pair->to;
  r.dn_nm = 20;
  r.land = CoastResolution::kIntermediate;
  Router router;
  auto result = router.Solve(r, *polar, wind);
  ASSERT_TRUE(result.ok()) << result.status();
  ASSERT_TRUE(result->route.reachable);
  ASSERT_FALSE(result->passage.spine.empty());
  ASSERT_FALSE(result->passage.scaled_segments.empty());
  ASSERT_TRUE(result->error_bar.has_value());
  const ErrorBar& bar = *result->error_bar;
  ASSERT_EQ(bar.grids.size(), 5u);
  double lo = bar.grids[0].voyage_hours, hi = lo;
  for (const GridRun& g : bar.grids) {
    ASSERT_TRUE(g.reachable) << g.dn_nm;
    lo = std::min(lo, g.voyage_hours);
    hi = std::max(hi, g.voyage_hours);
  }
  const double spread = hi - lo;
  EXPECT_GT(spread, 1e-9 * hi) << "the ladder's grids agree: " << bar.verdict;
  // A bound of the size the ladder's times show: at least the data range over the grids
  // (spread / (n - 1), E&H's Delta) and not orders of magnitude beyond the spread.
  ASSERT_TRUE(std::isfinite(bar.half_width_hours)) << bar.verdict;
  EXPECT_GE(bar.half_width_hours, spread / 4) << bar.verdict;
  EXPECT_LE(bar.half_width_hours, 100 * spread) << bar.verdict;
  EXPECT_NE(bar.verdict.find("turning points the router fixed"), std::string::npos) << bar.verdict;
  EXPECT_NE(bar.verdict.find("not of the optimum route"), std::string::npos) << bar.verdict;
  EXPECT_NE(bar.verdict.find("scaled to the segment"), std::string::npos) << bar.verdict;
  for (const ScaledSegment& seg : result->passage.scaled_segments) {
    EXPECT_LT(seg.scale, 1);
    // The coarsest grid (ratio 2) gets L / kMinSegmentRanks, at least kMinScaledCoarsestNm:
    // the fine grid then has 8 ranks on the segment, or fewer on one shorter than 4 nm.
    const double coarsest = seg.dn_nm * 2;
    EXPECT_NEAR(coarsest, std::max(seg.length_nm / kMinSegmentRanks, kMinScaledCoarsestNm), 1e-9)
        << "segment " << seg.segment;
    if (seg.length_nm >= kMinSegmentRanks * kMinScaledCoarsestNm) {
      EXPECT_EQ(seg.ranks, 2 * kMinSegmentRanks) << "segment " << seg.segment;
    } else {
      EXPECT_GE(seg.ranks, 2) << "segment " << seg.segment << ", " << seg.length_nm << " nm";
    }
    EXPECT_NEAR(seg.dn_nm, r.dn_nm * seg.scale, 1e-12);
  }
  // Every point at sea, legs included.
  std::vector<LatLon> all = RoutePoints(*result);
  const auto legs = LegPaths(*result);
  for (const auto& leg : legs) all.insert(all.end(), leg.begin(), leg.end());
  all.push_back(pair->sea);
  auto coast = Coastline::Load(CoastResolution::kIntermediate, BoxAround(all, 0.5));
  ASSERT_TRUE(coast.ok()) << coast.status();
  const testing_coast::PathLandCheck check(**coast);
  auto found = check.Check(pair->sea, RoutePoints(*result), kSampleNm);
  for (const auto& leg : legs) {
    const auto on_leg = check.Check(pair->sea, leg, kSampleNm);
    found.on_land.insert(found.on_land.end(), on_leg.on_land.begin(), on_leg.on_land.end());
  }
  EXPECT_TRUE(found.on_land.empty()) << found.on_land.size() << " samples on land";
  std::printf("roadtown-sanjuan d_n 20: %.4f h +- %.3g h, grids %.7f..%.7f h, %zu scaled; %s\n",
              result->route.voyage_hours, bar.half_width_hours, lo, hi,
              result->passage.scaled_segments.size(), bar.verdict.c_str());
}

std::string PairName(const ::testing::TestParamInfo<HarbourPair>& info) {
  std::string name;
  for (char c : info.param.id) name += std::isalnum(static_cast<unsigned char>(c)) ? c : '_';
  return name.empty() ? absl::StrCat("pair", info.index) : name;
}

INSTANTIATE_TEST_SUITE_P(Pairs, HarbourPairs, ::testing::ValuesIn(Pairs()), PairName);

}  // namespace
}  // namespace wxroute
