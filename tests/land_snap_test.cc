// Snapping a route's ends to water connected to the open sea, on real GSHHG coastlines (i, and
// h where Debian's gmt-gshhg-high is installed). Every new position is checked independently of
// the LandMask's water graph: at sea by a brute-force point-in-polygon parity over every loaded
// shoreline edge, and joined to the open sea by a flood fill of Coastline::IsLand samples
// 0.05 nm apart.
#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <cmath>
#include <queue>

#include "core/common/units.h"
#include "core/land/coastline.h"
#include "core/land/land_mask.h"
#include "core/polar/polar_catalog.h"
#include "core/router/router.h"
#include "core/weather/gridded_weather.h"
#include "tests/land_parity.h"

namespace wxroute {
namespace {

using ::testing::HasSubstr;

const std::string kData = WXROUTE_DATA_DIR;

bool Have(CoastResolution r) { return FindGshhgFile(r).ok(); }

#define REQUIRE(r)                                                                          \
  if (!Have(r)) {                                                                           \
    GTEST_SKIP() << "GSHHG " << CoastResolutionName(r) << " not installed (Debian package " \
                 << CoastResolutionPackage(r) << ", scripts/setup.sh)";                     \
  }                                                                                         \
  static_assert(true)

BoundingBox Around(const LatLon& p, double half_deg) {
  return {p.lat_deg - half_deg, p.lat_deg + half_deg, p.lon_deg - half_deg, p.lon_deg + half_deg};
}

std::shared_ptr<const LandMask> Mask(CoastResolution r, const LatLon& p, double half_deg) {
  auto m = LandMask::Build(r, Around(p, half_deg));
  EXPECT_TRUE(m.ok()) << m.status();
  return m.ok() ? *m : nullptr;
}

// Whether water samples `step_nm` apart (Coastline::IsLand) lead from p to the edge of the box
// of half-size half_deg around p: p is joined to water beyond the box.
bool FloodReachesBoxEdge(const Coastline& c, const LatLon& p, double half_deg, double step_nm) {
  const double dlat = step_nm / 60, dlon = step_nm / (60 * std::cos(DegToRad(p.lat_deg)));
  const int nr = static_cast<int>(half_deg / dlat), nc = static_cast<int>(half_deg / dlon);
  const int rows = 2 * nr + 1, cols = 2 * nc + 1;
  std::vector<uint8_t> seen(size_t(rows) * cols, 0);
  auto at = [&](int r, int col) -> LatLon {
    return {p.lat_deg + (r - nr) * dlat, p.lon_deg + (col - nc) * dlon};
  };
  std::queue<std::pair<int, int>> todo;
  if (c.IsLand(p)) return false;
  todo.push({nr, nc});
  seen[size_t(nr) * cols + nc] = 1;
  while (!todo.empty()) {
    const auto [r, col] = todo.front();
    todo.pop();
    if (r == 0 || col == 0 || r == rows - 1 || col == cols - 1) return true;
    for (auto [dr, dc] : {std::pair{1, 0}, {-1, 0}, {0, 1}, {0, -1}}) {
      const int r2 = r + dr, c2 = col + dc;
      uint8_t& s = seen[size_t(r2) * cols + c2];
      if (s) continue;
      s = 1;
      if (!c.IsLand(at(r2, c2))) {
        if (!c.SegmentCrossesLand(at(r, col), at(r2, c2))) {
          todo.push({r2, c2});
        } else {
          s = 0;  // may be reached from another side
        }
      }
    }
  }
  return false;
}

// The checks every moved end must pass.
void ExpectAtConnectedSea(const LandMask& mask, const SeaSnap& s, const LatLon& open_sea,
                          double flood_half_deg) {
  const Coastline& c = mask.coastline();
  ASSERT_GT(c.DistanceToCoastNm(open_sea, 2), 2) << "the reference point must be open sea";
  EXPECT_FALSE(ParityIsLand(c, open_sea, s.to)) << s.to.lat_deg << "," << s.to.lon_deg;
  EXPECT_FALSE(c.IsLand(s.to));
  EXPECT_TRUE(FloodReachesBoxEdge(c, s.to, flood_half_deg, 0.05))
      << "(" << s.to.lat_deg << ", " << s.to.lon_deg << ") is not joined to the open sea";
  EXPECT_NEAR(s.distance_nm, HaversineNm(s.from, s.to), 1e-9);
}

// Kiritimati, a raised coral atoll: its land holds inland lagoons. At h one of them (about
// 0.4 nm^2) holds this point, which is sea but closed off from the ocean.
TEST(SnapToConnectedSea, KiritimatiInlandLagoonIsEnclosedWater) {
  REQUIRE(CoastResolution::kHigh);
  const LatLon lagoon{1.8783, -157.3983};
  auto mask = Mask(CoastResolution::kHigh, lagoon, 0.3);
  ASSERT_TRUE(mask);
  const Coastline& c = mask->coastline();
  ASSERT_FALSE(c.IsLand(lagoon));
  // Closed at the water graph's sub-cell (0.125 nm at h): samples 0.15 nm apart cannot leave
  // it either (its outlet is a passage under 0.1 nm wide, which 0.05-nm samples do pass).
  EXPECT_FALSE(FloodReachesBoxEdge(c, lagoon, 0.3, 0.15)) << "the lagoon must be closed";
  EXPECT_FALSE(mask->ComponentIsOpen(mask->WaterComponent(lagoon)));
  // Nearest-sea snapping leaves it where it is (the old behaviour); connected snapping moves it.
  EXPECT_EQ(mask->NearestSea(lagoon, 10)->lat_deg, lagoon.lat_deg);
  auto s = mask->SnapToConnectedSea(lagoon, 10);
  ASSERT_TRUE(s.ok()) << s.status();
  EXPECT_EQ(s->reason, SnapReason::kEnclosedWater);
  EXPECT_GT(s->distance_nm, 0.05);
  EXPECT_LT(s->distance_nm, 2);
  ExpectAtConnectedSea(*mask, *s, {2.0, -157.7}, 0.3);
  // Too small a limit: an error naming the point, why and the limit.
  auto tight = mask->SnapToConnectedSea(lagoon, 0.2);
  ASSERT_EQ(tight.status().code(), absl::StatusCode::kFailedPrecondition);
  EXPECT_THAT(tight.status().message(), HasSubstr("(1.8783, -157.3983) is in enclosed water"));
  EXPECT_THAT(tight.status().message(), HasSubstr("within 0.2 nm"));
  // Connected to the other end: a route inside the lagoon stays there.
  auto same = mask->SnapToConnectedSea(lagoon, 10, mask->WaterComponent(lagoon));
  ASSERT_TRUE(same.ok());
  EXPECT_EQ(same->reason, SnapReason::kNone);
  EXPECT_EQ(same->to.lon_deg, lagoon.lon_deg);
}

// The Lac de Bizerte (Tunisia) is a 40-nm^2 lagoon whose canal is under 0.15 nm wide in the i
// and h shorelines (0.05-nm samples pass it, 0.15-nm ones do not): closed at the water graph's
// sub-cell (docs/land.md), like a bay whose mouth the shoreline nearly shuts. Menzel Bourguiba's
// town point is on its south-west shore, 1.4 nm from the lagoon, and must go to the open sea
// beyond the canal instead.
TEST(SnapToConnectedSea, BizerteLagoonBehindAClosedMouth) {
  const LatLon lagoon{37.1383, 9.8583}, menzel{37.153, 9.785};
  for (CoastResolution r : {CoastResolution::kIntermediate, CoastResolution::kHigh}) {
    REQUIRE(r);
    SCOPED_TRACE(CoastResolutionName(r));
    auto mask = Mask(r, lagoon, 0.4);
    ASSERT_TRUE(mask);
    const Coastline& c = mask->coastline();
    EXPECT_FALSE(FloodReachesBoxEdge(c, lagoon, 0.3, 0.15));
    auto near = mask->SnapToConnectedSea(menzel, 2);
    ASSERT_EQ(near.status().code(), absl::StatusCode::kFailedPrecondition);
    EXPECT_THAT(near.status().message(), HasSubstr("is on land"));
    EXPECT_THAT(near.status().message(), HasSubstr("is enclosed"));
    auto s = mask->SnapToConnectedSea(menzel, 20);
    ASSERT_TRUE(s.ok()) << s.status();
    EXPECT_EQ(s->reason, SnapReason::kOnLand);
    EXPECT_GT(s->distance_nm, 5);  // out through the canal's side, not into the lagoon
    ExpectAtConnectedSea(*mask, *s, {37.45, 9.95}, 0.3);
    auto in = mask->SnapToConnectedSea(lagoon, 20);
    ASSERT_TRUE(in.ok()) << in.status();
    EXPECT_EQ(in->reason, SnapReason::kEnclosedWater);
    ExpectAtConnectedSea(*mask, *in, {37.45, 9.95}, 0.3);
  }
}

// Town coordinates on land behind barrier islands or in harbours with narrow open mouths go to
// the nearest connected water, which is where they would have gone anyway (the water is open):
// Venice behind the Lido, Havana's harbour, and the demo's Moorea.
TEST(SnapToConnectedSea, TownsOnLandGoToConnectedWater) {
  REQUIRE(CoastResolution::kIntermediate);
  struct Town {
    const char* name;
    LatLon p;
    LatLon open_sea;
    double max_nm;
  };
  for (const Town& t : {Town{"Venice", {45.4375, 12.3358}, {45.2, 12.7}, 1.0},
                        Town{"Havana", {23.136, -82.359}, {23.3, -82.4}, 1.0},
                        Town{"Moorea", {-17.53, -149.83}, {-17.3, -149.9}, 1.6},
                        Town{"Cartagena", {10.391, -75.479}, {10.4, -75.7}, 2.5}}) {
    for (CoastResolution r : {CoastResolution::kIntermediate, CoastResolution::kHigh}) {
      if (!Have(r)) continue;
      SCOPED_TRACE(absl::StrCat(t.name, " ", CoastResolutionName(r)));
      auto mask = Mask(r, t.p, 0.4);
      ASSERT_TRUE(mask);
      ASSERT_TRUE(mask->IsLand(t.p));
      auto s = mask->SnapToConnectedSea(t.p, 10);
      ASSERT_TRUE(s.ok()) << s.status();
      EXPECT_EQ(s->reason, SnapReason::kOnLand);
      EXPECT_LT(s->distance_nm, t.max_nm);
      ExpectAtConnectedSea(*mask, *s, t.open_sea, 0.35);
      // Never farther than the nearest sea by more than a sub-cell.
      auto nearest = mask->NearestSea(t.p, 10);
      ASSERT_TRUE(nearest.ok());
      EXPECT_LT(s->distance_nm, HaversineNm(t.p, *nearest) + 0.3);
    }
  }
}

// A point at sea in connected water never moves: Tongatapu's Fanga'uta lagoon (open through a
// narrow mouth), open ocean, and a point just off a coast.
TEST(SnapToConnectedSea, ConnectedSeaNeverMoves) {
  REQUIRE(CoastResolution::kIntermediate);
  for (const LatLon p : {LatLon{-21.17, -175.15}, LatLon{-21.5, -175.5}, LatLon{-21.10, -175.25}}) {
    auto mask = Mask(CoastResolution::kIntermediate, p, 0.3);
    ASSERT_TRUE(mask);
    ASSERT_FALSE(mask->IsLand(p));
    EXPECT_TRUE(mask->ComponentIsOpen(mask->WaterComponent(p)));
    EXPECT_TRUE(FloodReachesBoxEdge(mask->coastline(), p, 0.25, 0.05));
    auto s = mask->SnapToConnectedSea(p, 10);
    ASSERT_TRUE(s.ok());
    EXPECT_EQ(s->reason, SnapReason::kNone);
    EXPECT_EQ(s->to.lat_deg, p.lat_deg);
    EXPECT_EQ(s->to.lon_deg, p.lon_deg);
    EXPECT_EQ(s->distance_nm, 0);
  }
}

TEST(SnapToConnectedSea, BadInputIsAnError) {
  REQUIRE(CoastResolution::kIntermediate);
  const LatLon p{-21.17, -175.15};
  auto mask = Mask(CoastResolution::kIntermediate, p, 0.2);
  ASSERT_TRUE(mask);
  EXPECT_EQ(mask->SnapToConnectedSea({NAN, 0}, 10).status().code(),
            absl::StatusCode::kInvalidArgument);
  EXPECT_EQ(mask->SnapToConnectedSea(p, -1).status().code(), absl::StatusCode::kInvalidArgument);
  EXPECT_EQ(mask->SnapToConnectedSea(p, INFINITY).status().code(),
            absl::StatusCode::kInvalidArgument);
  auto outside = mask->SnapToConnectedSea({10, 10}, 10);
  EXPECT_EQ(outside.status().code(), absl::StatusCode::kInvalidArgument);
  EXPECT_THAT(outside.status().message(), HasSubstr("outside the land raster"));
  EXPECT_EQ(mask->WaterComponent({10, 10}), -1);
}

// Through the router: the answer says where each end moved, how far and why.
TEST(SnapToConnectedSea, TheRouterReportsWhyEachEndMoved) {
  REQUIRE(CoastResolution::kHigh);
  auto polar = LoadPolar("boeck-v2", kData);
  ASSERT_TRUE(polar.ok());
  const UniformWeather wind(12, 90, std::nullopt, 0, 0);
  Router router;
  RouteRequest r;
  r.start = {1.8783, -157.3983};  // Kiritimati's inland lagoon (h)
  r.finish = {1.6, -157.9};       // open sea
  r.dn_nm = 3;
  r.error_bars = false;
  r.land = CoastResolution::kHigh;
  auto result = router.Solve(r, *polar, wind);
  ASSERT_TRUE(result.ok()) << result.status();
  ASSERT_TRUE(result->land->start_moved.has_value());
  EXPECT_EQ(result->land->start_moved->reason, SnapReason::kEnclosedWater);
  EXPECT_FALSE(result->land->finish_moved.has_value());
  r.max_snap_nm = 0.2;
  auto tight = router.Solve(r, *polar, wind);
  ASSERT_EQ(tight.status().code(), absl::StatusCode::kFailedPrecondition);
  EXPECT_THAT(tight.status().message(), HasSubstr("the start: the point (1.8783, -157.3983) is "
                                                  "in enclosed water at high resolution"));
}

}  // namespace
}  // namespace wxroute
