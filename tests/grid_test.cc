// The great-circle lattice (METHOD.md §1): dimensions, node placement, and the shared arc
// tables checked arc by arc against direct great-circle computations.
#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <cmath>

#include "core/common/units.h"
#include "core/grid/route_grid.h"

namespace wxroute {
namespace {

const LatLon kUpolu{-13.917, -171.750};
const LatLon kMoorea{-17.530, -149.830};

std::shared_ptr<const RouteGrid> Build(LatLon a, LatLon b, double dn,
                                       std::optional<double> half = std::nullopt) {
  GridSpec s;
  s.start = a;
  s.finish = b;
  s.dn_nm = dn;
  s.half_width_nm = half;
  auto g = RouteGrid::Build(s);
  EXPECT_TRUE(g.ok()) << g.status();
  return g.ok() ? *g : nullptr;
}

double AngleDiff(double a, double b) { return std::fabs(Wrap180(a - b)); }

TEST(Grid, DimensionsFollowTheMethod) {
  const double d = HaversineNm(kUpolu, kMoorea);
  auto g = Build(kUpolu, kMoorea, 10);
  const int n = static_cast<int>(std::round(d / 10));
  EXPECT_EQ(g->ranks(), n);
  EXPECT_EQ(g->nodes_per_rank(), n % 2 ? n : n + 1);
  EXPECT_NEAR(g->rank_spacing_nm(), d / (n + 1), 1e-9);
  EXPECT_EQ(g->arc_count(), 2 * int64_t{g->nodes_per_rank()} +
                                int64_t{n - 1} * g->nodes_per_rank() * g->nodes_per_rank());
  // About 1285 nm and 2.1 M arcs (METHOD.md §6, issue).
  EXPECT_NEAR(d, 1285, 10);
  EXPECT_NEAR(g->arc_count() / 1e6, 2.1, 0.1);
  auto narrow = Build(kUpolu, kMoorea, 10, 95.0);
  EXPECT_EQ(narrow->nodes_per_rank(), 19);  // 2 * floor(95 / 10) + 1
}

TEST(Grid, RankCentresLieOnTheGreatCircle) {
  auto g = Build(kUpolu, kMoorea, 20);
  const double d = g->route_nm();
  const int c = g->centre();
  for (int k = 0; k < g->ranks(); ++k) {
    const LatLon centre = g->node(k, c);
    EXPECT_NEAR(HaversineNm(kUpolu, centre), (k + 1) * d / (g->ranks() + 1), 1e-6);
    EXPECT_NEAR(HaversineNm(centre, kMoorea), d - (k + 1) * d / (g->ranks() + 1), 1e-6);
  }
}

TEST(Grid, RanksArePerpendicularToTheTrackWithSpacingDn) {
  auto g = Build(kUpolu, kMoorea, 20);
  const int c = g->centre();
  for (int k : {0, g->ranks() / 2, g->ranks() - 1}) {
    const LatLon centre = g->node(k, c);
    const double track = InitialBearingDeg(centre, kMoorea);
    for (int j : {0, c - 1, c + 1, g->nodes_per_rank() - 1}) {
      const LatLon p = g->node(k, j);
      EXPECT_NEAR(HaversineNm(centre, p), std::abs(j - c) * 20.0, 1e-6);
      EXPECT_NEAR(AngleDiff(InitialBearingDeg(centre, p), track), 90.0, 1e-6);
    }
  }
}

void ExpectTablesMatchDirectComputation(const RouteGrid& g) {
  const int m = g.nodes_per_rank();
  const int c = g.centre();
  for (int k = 0; k + 1 < g.ranks(); k += std::max(1, g.ranks() / 5)) {
    for (int i = 0; i < m; i += std::max(1, m / 7)) {
      for (int j = 0; j < m; j += std::max(1, m / 9)) {
        const LatLon a = g.node(k, i), b = g.node(k + 1, j);
        EXPECT_NEAR(g.arc_distance_nm(i)[j], HaversineNm(a, b), 1e-7) << k << " " << i << " " << j;
        EXPECT_NEAR(AngleDiff(g.arc_frame_bearing_deg(i)[j] + g.north_offset_deg(k, i),
                              InitialBearingDeg(a, b)),
                    0.0, 1e-7)
            << k << " " << i << " " << j;
      }
    }
  }
  for (int j = 0; j < m; j += std::max(1, m / 9)) {
    EXPECT_NEAR(g.arc_distance_nm(c)[j], HaversineNm(g.start(), g.node(0, j)), 1e-7);
    EXPECT_NEAR(AngleDiff(g.arc_frame_bearing_deg(c)[j] + g.start_north_offset_deg(),
                          InitialBearingDeg(g.start(), g.node(0, j))),
                0.0, 1e-7);
    const LatLon last = g.node(g.ranks() - 1, j);
    EXPECT_NEAR(g.arc_distance_nm(j)[c], HaversineNm(last, g.finish()), 1e-7);
    EXPECT_NEAR(AngleDiff(g.arc_frame_bearing_deg(j)[c] + g.north_offset_deg(g.ranks() - 1, j),
                          InitialBearingDeg(last, g.finish())),
                0.0, 1e-7);
  }
  for (int i = 0; i < m; i += std::max(1, m / 5)) {
    for (int j = 0; j < m; ++j) {
      const double b = DegToRad(g.arc_frame_bearing_deg(i)[j]);
      EXPECT_NEAR(g.arc_frame_bearing_sin(i)[j], std::sin(b), 1e-12);
      EXPECT_NEAR(g.arc_frame_bearing_cos(i)[j], std::cos(b), 1e-12);
    }
  }
}

TEST(Grid, SharedArcTablesMatchEveryRank) {
  ExpectTablesMatchDirectComputation(*Build(kUpolu, kMoorea, 25));
}

TEST(Grid, AcrossTheAntimeridian) {
  // Fiji (Suva) to Tongatapu: the track crosses 180.
  auto g = Build({-18.14, 178.44}, {-21.21, -175.15}, 10);
  ExpectTablesMatchDirectComputation(*g);
  const BoundingBox box = g->bounding_box();
  EXPECT_LT(box.lon_min_deg, 178.44);
  EXPECT_GT(box.lon_max_deg, 180.0);  // unwrapped east of the antimeridian
  EXPECT_LT(box.lon_max_deg - box.lon_min_deg, 30.0);
  for (int k = 0; k < g->ranks(); ++k) {
    for (int j = 0; j < g->nodes_per_rank(); ++j) {
      EXPECT_GE(g->node(k, j).lon_deg, -180.0);
      EXPECT_LT(g->node(k, j).lon_deg, 180.0);
    }
  }
}

TEST(Grid, OverThePole) {
  auto g = Build({80, 0}, {80, 180}, 20, 200.0);
  ExpectTablesMatchDirectComputation(*g);
}

TEST(Grid, BadInputIsRefusedWithAClearMessage) {
  GridSpec s;
  s.start = kUpolu;
  s.finish = kMoorea;
  s.dn_nm = 0;
  EXPECT_THAT(RouteGrid::Build(s).status().message(), testing::HasSubstr("must be a number > 0"));
  s.dn_nm = std::nan("");
  EXPECT_FALSE(RouteGrid::Build(s).ok());
  s.dn_nm = 10;
  s.start = {91, 0};
  EXPECT_THAT(RouteGrid::Build(s).status().message(), testing::HasSubstr("-90 to 90"));
  s.start = {0, std::numeric_limits<double>::infinity()};
  EXPECT_THAT(RouteGrid::Build(s).status().message(), testing::HasSubstr("not finite"));
  s.start = kMoorea;
  EXPECT_THAT(RouteGrid::Build(s).status().message(), testing::HasSubstr("same point"));
  s.start = {10, 20};
  s.finish = {-10, -160};
  EXPECT_THAT(RouteGrid::Build(s).status().message(), testing::HasSubstr("antipodal"));
  s.start = kUpolu;
  s.finish = kMoorea;
  s.half_width_nm = -5;
  EXPECT_THAT(RouteGrid::Build(s).status().message(), testing::HasSubstr("half-width"));
}

TEST(Grid, OverBudgetNamesTheLargestDnThatFits) {
  GridSpec s;
  s.start = kUpolu;
  s.finish = kMoorea;
  s.dn_nm = 1;
  s.max_arcs = 2'200'000;
  auto g = RouteGrid::Build(s);
  ASSERT_EQ(g.status().code(), absl::StatusCode::kResourceExhausted);
  EXPECT_THAT(g.status().message(), testing::HasSubstr("smallest d_n that fits"));
  // The d_n it names must fit, and 10 nm (2.1 M arcs) does.
  const std::string msg(g.status().message());
  const double fits = std::stod(msg.substr(msg.rfind("is ") + 3));
  EXPECT_LE(fits, 10.0);
  s.dn_nm = fits;
  EXPECT_TRUE(RouteGrid::Build(s).ok());
}

}  // namespace
}  // namespace wxroute
