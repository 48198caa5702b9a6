// The great-circle lattices (docs/lattice.md): dimensions, node placement, the
// converging lattice's cone, and the shared arc tables checked arc by arc against direct
// great-circle computations.
#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <cmath>
#include <cstring>
#include <vector>

#include "core/common/units.h"
#include "core/grid/huge_pages.h"
#include "core/grid/route_grid.h"
#include "tests/grid_test_support.h"

namespace wxroute {
namespace {

const LatLon kUpolu{-13.917, -171.750};
const LatLon kMoorea{-17.530, -149.830};

using testing_support::BuildGrid;

double AngleDiff(double a, double b) { return std::fabs(Wrap180(a - b)); }

TEST(Grid, DimensionsFollowTheMethod) {
  const double d = HaversineNm(kUpolu, kMoorea);
  auto g = BuildGrid(kUpolu, kMoorea, 10);
  const int n = static_cast<int>(std::round(d / 10));
  EXPECT_EQ(g->ranks(), n);
  EXPECT_EQ(g->nodes_per_rank(), n % 2 ? n : n + 1);
  EXPECT_NEAR(g->rank_spacing_nm(), d / (n + 1), 1e-9);
  EXPECT_EQ(g->arc_count(), 2 * int64_t{g->nodes_per_rank()} +
                                int64_t{n - 1} * g->nodes_per_rank() * g->nodes_per_rank());
  // About 1285 nm and 2.1 M arcs (docs/paper-method.md §6, issue).
  EXPECT_NEAR(d, 1285, 10);
  EXPECT_NEAR(g->arc_count() / 1e6, 2.1, 0.1);
  auto narrow = BuildGrid(kUpolu, kMoorea, 10, 95.0);
  EXPECT_EQ(narrow->nodes_per_rank(), 19);  // 2 * floor(95 / 10) + 1
}

TEST(Grid, RankCentresLieOnTheGreatCircle) {
  auto g = BuildGrid(kUpolu, kMoorea, 20);
  const double d = g->route_nm();
  const int c = g->centre();
  for (int k = 0; k < g->ranks(); ++k) {
    const LatLon centre = g->node(k, c);
    EXPECT_NEAR(HaversineNm(kUpolu, centre), (k + 1) * d / (g->ranks() + 1), 1e-6);
    EXPECT_NEAR(HaversineNm(centre, kMoorea), d - (k + 1) * d / (g->ranks() + 1), 1e-6);
  }
}

TEST(Grid, RanksArePerpendicularToTheTrackWithSpacingDn) {
  auto g = BuildGrid(kUpolu, kMoorea, 20);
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
  for (int k = 0; k + 1 < g.ranks(); ++k) {  // every rank: the tables are shared by all
    for (int i = 0; i < m; i += std::max(1, m / 7)) {
      const int step = std::max(1, g.arc_width(i) / 9);
      for (int j = g.arc_lo(i); j <= g.arc_hi(i); j += step) {
        const LatLon a = g.node(k, i), b = g.node(k + 1, j);
        const RouteGrid::Arc arc = g.arc(i, j);
        EXPECT_NEAR(arc.distance_nm, HaversineNm(a, b), 1e-7) << k << " " << i << " " << j;
        EXPECT_NEAR(
            AngleDiff(arc.frame_bearing_deg + g.north_offset_deg(k, i), InitialBearingDeg(a, b)),
            0.0, 1e-7)
            << k << " " << i << " " << j;
      }
    }
  }
  // S joins every node of rank 1 and every node of rank n joins F, in both lattices.
  const RouteGrid::ArcRow start = g.start_row();
  EXPECT_EQ(start.lo, 0);
  EXPECT_EQ(start.len, m);
  for (int j = 0; j < m; j += std::max(1, m / 9)) {
    EXPECT_NEAR(g.start_arc(j).distance_nm, HaversineNm(g.start(), g.node(0, j)), 1e-7);
    EXPECT_EQ(start.distance_nm[j], g.start_arc(j).distance_nm);
    EXPECT_NEAR(AngleDiff(g.start_arc(j).frame_bearing_deg + g.start_north_offset_deg(),
                          InitialBearingDeg(g.start(), g.node(0, j))),
                0.0, 1e-7);
    const LatLon last = g.node(g.ranks() - 1, j);
    EXPECT_NEAR(g.finish_arc(j).distance_nm, HaversineNm(last, g.finish()), 1e-7);
    EXPECT_NEAR(AngleDiff(g.finish_arc(j).frame_bearing_deg + g.north_offset_deg(g.ranks() - 1, j),
                          InitialBearingDeg(last, g.finish())),
                0.0, 1e-7);
    // The same geometry as the centre row and column of the rank tables.
    if (g.HasArc(c, j)) {
      EXPECT_EQ(g.start_arc(j).frame_bearing_deg, g.arc(c, j).frame_bearing_deg);
    }
    if (g.HasArc(j, c)) {
      EXPECT_EQ(g.finish_arc(j).distance_nm, g.arc(j, c).distance_nm);
    }
  }
  for (int i = 0; i < m; i += std::max(1, m / 5)) {
    for (int j = g.arc_lo(i); j <= g.arc_hi(i); ++j) {
      const RouteGrid::Arc arc = g.arc(i, j);
      const double b = DegToRad(arc.frame_bearing_deg);
      EXPECT_NEAR(arc.frame_bearing_sin, std::sin(b), 1e-12);
      EXPECT_NEAR(arc.frame_bearing_cos, std::cos(b), 1e-12);
      // The row pointers and the entry agree.
      EXPECT_EQ(g.arc_distance_nm(i)[j - g.arc_lo(i)], arc.distance_nm);
    }
  }
}

TEST(Grid, SharedArcTablesMatchEveryRank) {
  ExpectTablesMatchDirectComputation(*BuildGrid(kUpolu, kMoorea, 25));
  ExpectTablesMatchDirectComputation(
      *BuildGrid(kUpolu, kMoorea, 25, std::nullopt, Lattice::kConverging));
  // In the paper's lattice the rows are whole: entry j is destination j.
  auto g = BuildGrid(kUpolu, kMoorea, 25);
  EXPECT_EQ(g->row_stride(), g->nodes_per_rank());
  for (int i = 0; i < g->nodes_per_rank(); ++i) {
    EXPECT_EQ(g->arc_lo(i), 0);
    EXPECT_EQ(g->arc_hi(i), g->nodes_per_rank() - 1);
  }
}

TEST(Grid, AcrossTheAntimeridian) {
  // Fiji (Suva) to Tongatapu: the track crosses 180.
  ExpectTablesMatchDirectComputation(
      *BuildGrid({-18.14, 178.44}, {-21.21, -175.15}, 10, std::nullopt, Lattice::kConverging));
  auto g = BuildGrid({-18.14, 178.44}, {-21.21, -175.15}, 10);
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
  ExpectTablesMatchDirectComputation(*BuildGrid({80, 0}, {80, 180}, 20, 200.0));
  ExpectTablesMatchDirectComputation(
      *BuildGrid({80, 0}, {80, 180}, 20, 200.0, Lattice::kConverging));
}

TEST(ConvergingGrid, NodeSpacingIsDnOverK) {
  const double d = HaversineNm(kUpolu, kMoorea);
  for (double dn : {40.0, 20.0, 15.0, 10.0, 5.0, 2.5}) {
    auto g = BuildGrid(kUpolu, kMoorea, dn, std::nullopt, Lattice::kConverging);
    ASSERT_TRUE(g);
    EXPECT_EQ(g->lattice(), Lattice::kConverging);
    const double k = kConvergingK0 * std::sqrt(kConvergingRefDnNm / dn);
    const double delta = dn / k;
    EXPECT_NEAR(g->node_spacing_nm(), delta, 1e-12 * dn);
    // Ranks as in the paper's lattice.
    const int n = static_cast<int>(std::round(d / dn));
    EXPECT_EQ(g->ranks(), n);
    EXPECT_NEAR(g->rank_spacing_nm(), d / (n + 1), 1e-9);
    // As wide as the paper's lattice: half-width (m_paper - 1) / 2 * d_n.
    const int paper_m = n % 2 ? n : n + 1;
    const double half = (paper_m - 1) / 2 * dn;
    EXPECT_EQ(g->nodes_per_rank(), 2 * static_cast<int>(std::floor(half / delta + 1e-9)) + 1) << dn;
    // Nodes are delta apart along the rank, and the centre row is the great circle.
    const int c = g->centre();
    for (int k2 : {0, g->ranks() / 2, g->ranks() - 1}) {
      const LatLon centre = g->node(k2, c);
      EXPECT_NEAR(HaversineNm(kUpolu, centre), (k2 + 1) * d / (n + 1), 1e-6);
      EXPECT_NEAR(HaversineNm(centre, kMoorea), d - (k2 + 1) * d / (n + 1), 1e-6);
      for (int j : {0, c - 1, c + 1, g->nodes_per_rank() - 1}) {
        EXPECT_NEAR(HaversineNm(centre, g->node(k2, j)), std::abs(j - c) * delta, 1e-6);
      }
    }
  }
  // d_n = 10: K = 4, delta = 2.5 nm, 2 * 256 + 1 nodes; a set half-width is honoured.
  auto g = BuildGrid(kUpolu, kMoorea, 10, std::nullopt, Lattice::kConverging);
  EXPECT_EQ(g->node_spacing_nm(), 2.5);
  EXPECT_EQ(g->nodes_per_rank(), 513);
  EXPECT_EQ(BuildGrid(kUpolu, kMoorea, 10, 95.0, Lattice::kConverging)->nodes_per_rank(),
            2 * 38 + 1);
  // The paper's lattice: nodes d_n apart.
  EXPECT_EQ(BuildGrid(kUpolu, kMoorea, 10)->node_spacing_nm(), 10.0);
  EXPECT_EQ(GridSpec{}.lattice, Lattice::kConverging);  // the default
}

TEST(ConvergingGrid, ConeRangesAndArcCountsMatchABruteForceCount) {
  for (double dn : {40.0, 20.0, 10.0}) {
    for (std::optional<double> half :
         {std::optional<double>(), std::optional<double>(30.0), std::optional<double>(3.0)}) {
      auto g = BuildGrid(kUpolu, kMoorea, dn, half, Lattice::kConverging);
      ASSERT_TRUE(g);
      const int m = g->nodes_per_rank(), c = g->centre();
      const double tan_max = std::tan(DegToRad(kConeMaxDeg));
      // Brute force: every pair (i, j) whose cross-track offsets differ by at most
      // tan(theta_max) x the rank spacing is an arc, and nothing else.
      int64_t per_rank = 0, width_max = 0;
      for (int i = 0; i < m; ++i) {
        int lo = m, hi = -1;
        for (int j = 0; j < m; ++j) {
          const bool in = std::abs(j - i) * g->node_spacing_nm() <=
                          tan_max * g->rank_spacing_nm() * (1 + 1e-12);
          EXPECT_EQ(g->HasArc(i, j), in) << dn << " " << i << " " << j;
          if (in) {
            lo = std::min(lo, j);
            hi = std::max(hi, j);
            ++per_rank;
          }
        }
        EXPECT_EQ(g->arc_lo(i), lo);
        EXPECT_EQ(g->arc_hi(i), hi);
        EXPECT_EQ(g->arc_width(i), hi - lo + 1);  // one contiguous range
        width_max = std::max<int64_t>(width_max, hi - lo + 1);
      }
      EXPECT_EQ(g->row_stride(), width_max);
      // S to every node of rank 1, every node of rank n to F.
      EXPECT_EQ(g->arc_count(), m + m + (g->ranks() - 1) * per_rank) << dn;
      EXPECT_GE(g->arc_lo(c), 0);
      EXPECT_EQ(RouteGrid::TableEntries(m, g->cone_half_nodes()), int64_t{m} * width_max);
      // Plan finds the same counts without building.
      GridSpec spec = g->spec();
      auto plan = RouteGrid::Plan(spec);
      ASSERT_TRUE(plan.ok());
      EXPECT_EQ(plan->arcs, g->arc_count());
      EXPECT_EQ(plan->nodes_per_rank, m);
      EXPECT_EQ(plan->cone_half_nodes, g->cone_half_nodes());
      EXPECT_EQ(plan->node_spacing_nm, g->node_spacing_nm());
      EXPECT_EQ(plan->table_entries, int64_t{m} * width_max);
    }
  }
  // At d_n = 10: w = floor(tan 72 x 9.95 / 2.5) = 12 nodes either side, 25 wide.
  auto g = BuildGrid(kUpolu, kMoorea, 10, std::nullopt, Lattice::kConverging);
  EXPECT_EQ(g->cone_half_nodes(),
            static_cast<int>(std::tan(DegToRad(kConeMaxDeg)) * g->rank_spacing_nm() / 2.5));
  // Counts saturate instead of overflowing.
  EXPECT_EQ(RouteGrid::ArcCount(1'000'000'000, 1'000'000'001, 1'000'000'000), INT64_MAX);
  EXPECT_EQ(RouteGrid::ArcCount(3, 5, 4), 2 * 5 + 2 * 25);  // the paper's count at w >= m - 1
  EXPECT_EQ(RouteGrid::ArcCount(3, 5, 1), 2 * 5 + 2 * (5 * 3 - 2));
}

TEST(ConvergingGrid, HeadingsRefineWithDn) {
  // The smallest heading step next to the track, atan(delta / rank spacing): fixed at 45
  // degrees in the paper's lattice, shrinking as sqrt(d_n) in the converging one.
  double previous = 90;
  for (double dn : {20.0, 10.0, 5.0, 2.5}) {
    auto p = BuildGrid(kUpolu, kMoorea, dn);
    auto g = BuildGrid(kUpolu, kMoorea, dn, std::nullopt, Lattice::kConverging);
    const int c = g->centre();
    EXPECT_NEAR(p->arc(p->centre(), p->centre() + 1).frame_bearing_deg -
                    p->arc(p->centre(), p->centre()).frame_bearing_deg,
                -45.0, 1.0);
    const double step = std::fabs(g->arc(c, c + 1).frame_bearing_deg - 90.0);
    EXPECT_LT(step, previous * 0.8) << dn;
    previous = step;
    // The straight course is an arc: the centre row to the centre row, bearing 090 in the frame.
    EXPECT_NEAR(g->arc(c, c).frame_bearing_deg, 90.0, 1e-9);
    EXPECT_NEAR(g->arc(c, c).distance_nm, g->rank_spacing_nm(), 1e-9);
  }
}

TEST(ConvergingGrid, BadConeAndBudgetAreRefused) {
  GridSpec s;
  s.start = kUpolu;
  s.finish = kMoorea;
  s.cone_max_deg = 89;
  EXPECT_THAT(RouteGrid::Build(s).status().message(), testing::HasSubstr("30 to 85 degrees"));
  s.cone_max_deg = std::nan("");
  EXPECT_FALSE(RouteGrid::Build(s).ok());
  s.cone_max_deg = kConeMaxDeg;
  s.lattice = static_cast<Lattice>(7);
  EXPECT_THAT(RouteGrid::Build(s).status().message(), testing::HasSubstr("paper or converging"));
  s.lattice = Lattice::kConverging;
  s.dn_nm = 1;
  s.max_arcs = 2'000'000;
  auto g = RouteGrid::Build(s);
  ASSERT_EQ(g.status().code(), absl::StatusCode::kResourceExhausted);
  const std::string msg(g.status().message());
  EXPECT_THAT(msg, testing::HasSubstr("converging grid"));
  const double fits = std::stod(msg.substr(msg.rfind("is ") + 3));
  s.dn_nm = fits;
  EXPECT_TRUE(RouteGrid::Build(s).ok()) << fits;
  // One rank but a huge half-width: few arcs, too many nodes and table entries.
  s.finish = {kUpolu.lat_deg, kUpolu.lon_deg + 0.1};
  s.dn_nm = 10;
  s.half_width_nm = 4000;
  s.max_arcs = 100'000;
  s.lattice = Lattice::kPaper;
  EXPECT_EQ(RouteGrid::Build(s).status().code(), absl::StatusCode::kResourceExhausted);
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
  s.lattice = Lattice::kPaper;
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

// BoundingBoxFor (what the router's land raster is sized by before any grid is built) is the
// built grid's box bit for bit: both lattices, several d_n and half-widths, routes across the
// antimeridian, over and near the poles, along the equator and the meridians, and random ones.
TEST(Grid, BoundingBoxForEqualsTheBuiltGridsBoxBitForBit) {
  std::vector<std::pair<LatLon, LatLon>> routes = {{kUpolu, kMoorea},
                                                   {{-17.53, -149.83}, {-9.80, -139.03}},
                                                   {{-18.0, 178.0}, {-21.0, -175.0}},
                                                   {{80.0, 0.0}, {80.0, 180.0}},
                                                   {{89.0, 10.0}, {70.0, 100.0}},
                                                   {{0.0, -140.0}, {0.0, -130.0}},
                                                   {{-60.0, 20.0}, {-10.0, 20.0}},
                                                   {{10.0, 359.0}, {12.0, 2.0}},
                                                   {{-85.0, -170.0}, {-80.0, 170.0}},
                                                   {{45.0, -179.9}, {45.0, 179.9}}};
  uint64_t state = 12345;
  auto uniform = [&](double lo, double hi) {
    state = state * 6364136223846793005ULL + 1442695040888963407ULL;
    return lo + (hi - lo) * double(state >> 11) / double(1ULL << 53);
  };
  for (int i = 0; i < 40; ++i) {
    const LatLon a{uniform(-85, 85), uniform(-180, 360)};
    const LatLon b = DestinationPoint(a, uniform(0, 360), uniform(30, 1500));
    routes.push_back({a, b});
  }
  int compared = 0;
  for (const auto& [a, b] : routes) {
    for (Lattice lattice : {Lattice::kConverging, Lattice::kPaper}) {
      for (double dn : {10.0, 12.5, 17.5, 40.0}) {
        for (std::optional<double> half : {std::optional<double>(), std::optional<double>(80.0)}) {
          GridSpec s;
          s.start = a;
          s.finish = b;
          s.dn_nm = dn;
          s.half_width_nm = half;
          s.lattice = lattice;
          auto grid = RouteGrid::Build(s);
          auto box = RouteGrid::BoundingBoxFor(s);
          ASSERT_EQ(grid.ok(), box.ok()) << grid.status() << " / " << box.status();
          if (!grid.ok()) {
            EXPECT_EQ(grid.status(), box.status());
            continue;
          }
          const BoundingBox g = (*grid)->bounding_box();
          const double want[4] = {g.lat_min_deg, g.lat_max_deg, g.lon_min_deg, g.lon_max_deg};
          const double got[4] = {box->lat_min_deg, box->lat_max_deg, box->lon_min_deg,
                                 box->lon_max_deg};
          for (int q = 0; q < 4; ++q) {
            ASSERT_EQ(std::memcmp(&want[q], &got[q], sizeof(double)), 0)
                << "(" << a.lat_deg << ", " << a.lon_deg << ") -> (" << b.lat_deg << ", "
                << b.lon_deg << ") " << LatticeName(lattice) << " d_n " << dn << " field " << q
                << ": " << got[q] << " vs " << want[q];
          }
          ++compared;
        }
      }
    }
  }
  EXPECT_GT(compared, 600);
}

// Every node is the frame's point converted by LatLonFromVec, bit for bit (Build hoists the
// cross-track trigonometry and skips fmod where angles are in range), and its north offset the
// initial bearing from it to the route frame's pole within 1e-12 degrees (Build takes it from
// the node's and the pole's vectors with one atan2; InitialBearingDeg needs two sincos more).
TEST(Grid, NorthOffsetsAreTheBearingToTheFramePole) {
  double worst = 0;
  const std::pair<LatLon, LatLon> routes[] = {
      {kUpolu, kMoorea}, {{-18.0, 178.0}, {-21.0, -175.0}}, {{80.0, 0.0}, {80.0, 180.0}}};
  for (const auto& [from, to] : routes) {
    for (Lattice lattice : {Lattice::kConverging, Lattice::kPaper}) {
      const auto g = BuildGrid(from, to, 20, 300.0, lattice);
      ASSERT_NE(g, nullptr);
      const Vec3 s = VecFromLatLon(from), f = VecFromLatLon(to);
      Vec3 p = {s[1] * f[2] - s[2] * f[1], s[2] * f[0] - s[0] * f[2], s[0] * f[1] - s[1] * f[0]};
      const double len = std::sqrt(p[0] * p[0] + p[1] * p[1] + p[2] * p[2]);
      p = {p[0] / len, p[1] / len, p[2] / len};
      const LatLon pole = LatLonFromVec(p);
      const Vec3 e2 = {p[1] * s[2] - p[2] * s[1], p[2] * s[0] - p[0] * s[2],
                       p[0] * s[1] - p[1] * s[0]};
      const double da = g->route_nm() / kEarthRadiusNm / (g->ranks() + 1);
      const double dc = g->node_spacing_nm() / kEarthRadiusNm;
      for (int k = 0; k < g->ranks(); ++k) {
        const double ca = std::cos((k + 1) * da), sa = std::sin((k + 1) * da);
        for (int j = 0; j < g->nodes_per_rank(); ++j) {
          // The node: cos c (cos a e1 + sin a e2) + sin c pole, converted by LatLonFromVec.
          const double c = (j - g->centre()) * dc;
          const double cc = std::cos(c), sc = std::sin(c);
          const LatLon node = LatLonFromVec({cc * (ca * s[0] + sa * e2[0]) + sc * p[0],
                                             cc * (ca * s[1] + sa * e2[1]) + sc * p[1],
                                             cc * (ca * s[2] + sa * e2[2]) + sc * p[2]});
          const LatLon got_node = g->node(k, j);
          ASSERT_EQ(std::memcmp(&node.lat_deg, &got_node.lat_deg, sizeof(double)), 0)
              << k << " " << j;
          ASSERT_EQ(std::memcmp(&node.lon_deg, &got_node.lon_deg, sizeof(double)), 0)
              << k << " " << j;
          const double want = InitialBearingDeg(g->node(k, j), pole);
          const double got = g->north_offset_deg(k, j);
          ASSERT_GE(got, 0);
          ASSERT_LT(got, 360);
          ASSERT_NEAR(AngleDiff(got, want), 0, 1e-12) << k << " " << j;
          worst = std::max(worst, std::fabs(AngleDiff(got, want)));
        }
      }
    }
  }
  std::printf("[ grid ] north offsets: worst difference from InitialBearingDeg %.3g degrees\n",
              worst);
}

// The geometry's allocator: large blocks aligned to huge pages, small ones as operator new, and
// either kind a working vector (grown across the threshold, copied, compared).
TEST(HugePages, LargeBlocksAreAlignedAndVectorsWork) {
  std::vector<double, HugePageAllocator<double>> big(3 * kHugePageMinBytes / sizeof(double), 1.5);
  EXPECT_EQ(reinterpret_cast<uintptr_t>(big.data()) % kHugePageBytes, 0u);
  big[big.size() - 1] = 2.5;
  std::vector<double, HugePageAllocator<double>> small(10, 0.5);
  for (int i = 0; i < 200'000; ++i) small.push_back(i);  // crosses 1 MiB on the way
  EXPECT_EQ(small[9], 0.5);
  EXPECT_EQ(small.back(), 199'999);
  const auto copy = big;
  EXPECT_EQ(copy, big);
  EXPECT_EQ(copy.back(), 2.5);
}

}  // namespace
}  // namespace wxroute
