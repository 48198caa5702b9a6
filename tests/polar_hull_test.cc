// The polar's convex hull (core/polar/polar_hull.h) and the hull's arc costs
// (core/cost/arc_cost.h, ArcModel::kHull), against the independent hull of
// tests/exact_reference.h.
#include "core/polar/polar_hull.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <random>
#include <string>
#include <vector>

#include "core/common/units.h"
#include "core/cost/arc_cost.h"
#include "core/polar/polar_io.h"
#include "tests/exact_reference.h"

namespace wxroute {
namespace {

const char* const kShipped[] = {"boeck-v2", "tongiaki", "first40-orgi", "first40-farr"};

Polar Shipped(const std::string& name) {
  auto p = ReadPolarFile(std::string(WXROUTE_DATA_DIR) + "/polars/" + name + ".csv");
  EXPECT_TRUE(p.ok()) << p.status();
  return *p;
}

exact::Table RawTable(const Polar& p) { return {p.twa_deg(), p.tws_kn(), p.speed_kn()}; }

// 6 kn at TWA >= 50 and nothing closer, at every TWS (the case).
Polar Tack50() { return *Polar::Create("tack50", {50, 180}, {5, 30}, {6, 6, 6, 6}); }

TEST(PolarHull, TacksAtFiftyDegreesUpwind) {
  const Polar polar = Tack50();
  const PolarHull& hull = polar.hull();
  const double vmg = 6 * std::cos(DegToRad(50));
  EXPECT_NEAR(hull.SpeedKn(0, 10), vmg, 1e-9);
  // Along the tacking edge r = vmg / cos(beta), linear between the table's steps.
  EXPECT_NEAR(hull.SpeedKn(30, 10), vmg / std::cos(DegToRad(30)), 2e-4 * vmg);
  EXPECT_NEAR(hull.SpeedKn(50, 10), 6, 1e-9);
  EXPECT_NEAR(hull.SpeedKn(120, 10), 6, 1e-9);
  const PolarHull::Mix mix = hull.MixAt(0, 10);
  ASSERT_FALSE(mix.single);
  EXPECT_NEAR(std::fabs(mix.twa1_deg), 50, 0.11);
  EXPECT_NEAR(mix.twa2_deg, -mix.twa1_deg, 0.2);
  EXPECT_TRUE(hull.MixAt(90, 10).single);
}

TEST(PolarHull, ShipsPolarsWithinTheStatedBoundOfTheExactHull) {
  for (const char* name : kShipped) {
    const Polar polar = Shipped(name);
    const exact::Table raw = RawTable(polar);
    const PolarHull& hull = polar.hull();
    double worst_grid = 0, worst_any = 0, worst_blend = 0;
    std::vector<double> speeds = polar.tws_kn();
    for (double w : {3.0, 8.0, 12.0, 16.0, 9.1, 13.7}) speeds.push_back(w);
    for (size_t k = 0; k < speeds.size(); ++k) {
      const double w = speeds[k];
      const bool tabulated = k < polar.tws_kn().size();
      const exact::Hull ref = exact::HullAt(raw, w);
      for (double beta = 0; beta <= 180; beta += 0.25) {
        const double r = ref.Radius(beta);
        const double got = hull.SpeedKn(beta, w);
        // The hull is never slower than the polar itself.
        EXPECT_GE(got, polar.SpeedKn(beta, w) * (1 - 1e-12) - 1e-12) << name << " " << w;
        if (r < 0.05) continue;
        const double e = std::fabs(got - r) / r;
        const bool on_grid = std::fmod(beta, PolarHull::kStepDeg) == 0;
        if (!tabulated) {
          worst_blend = std::max(worst_blend, e);
        } else if (on_grid) {
          worst_grid = std::max(worst_grid, e);
        } else {
          worst_any = std::max(worst_any, e);
        }
      }
    }
    std::printf("%-13s hull vs exact: table steps %.2e, between steps %.2e, blended TWS %.2e\n",
                name, worst_grid, worst_any, worst_blend);
    EXPECT_LT(worst_grid, 5e-6) << name;
    EXPECT_LT(worst_any, 2e-4) << name;
    EXPECT_LT(worst_blend, 1e-3) << name;
  }
}

TEST(PolarHull, ArcCostWithoutCurrentIsDistanceOverHullSpeed) {
  const Polar polar = Shipped("first40-farr");
  NodeConditions c;
  c.tws_kn = 12;
  c.twd_deg = 30;
  c.wave_factor = 0.94;
  NodeCost node;
  MakeNodeCost(c, polar, 1.1, 10.0, ArcModel::kHull, &node);
  for (double brg = 0; brg < 360; brg += 7.5) {
    const ArcSailing s = SailArc(node, 12.0, brg, std::sin(DegToRad(brg)), std::cos(DegToRad(brg)));
    const double r = 1.1 * 0.94 * polar.hull().SpeedKn(brg - 20.0, 12);
    ASSERT_TRUE(s.feasible);
    EXPECT_NEAR(s.hours, 12.0 / r, 1e-12 * s.hours) << brg;
    EXPECT_NEAR(s.sog_kn, r, 1e-12);
    // The mix of the two headings makes good the course at the hull speed.
    const double h1 = DegToRad(s.heading_frame_deg), h2 = DegToRad(s.heading2_frame_deg);
    const double ex =
        s.share1 * s.stw_kn * std::sin(h1) + (1 - s.share1) * s.stw2_kn * std::sin(h2);
    const double ny =
        s.share1 * s.stw_kn * std::cos(h1) + (1 - s.share1) * s.stw2_kn * std::cos(h2);
    const double b = DegToRad(brg);
    EXPECT_NEAR(ex * std::cos(b) - ny * std::sin(b), 0.0, 0.02 * r) << brg;  // across
    EXPECT_NEAR(ex * std::sin(b) + ny * std::cos(b), r, 0.01 * r) << brg;    // along
    EXPECT_GE(s.share1, 0.5 - 1e-9);  // the first heading is the nearer one, sailed longer
  }
}

TEST(PolarHull, HeadingAgainstACurrentMatchesTheExactBestSpeed) {
  std::mt19937_64 rng(11);
  std::uniform_real_distribution<double> u01(0, 1);
  double worst = 0;
  int feasible = 0, beyond = 0, cases = 0;
  for (const char* name : kShipped) {
    const Polar polar = Shipped(name);
    const exact::Table raw = RawTable(polar);
    for (int trial = 0; trial < 60; ++trial) {
      NodeConditions c;
      c.tws_kn = polar.tws_kn()[1 + trial % (polar.tws_kn().size() - 1)];  // tabulated
      c.twd_deg = 360 * u01(rng);
      c.has_current = true;
      c.current_kn = 2.5 * u01(rng);
      c.current_towards_deg = 360 * u01(rng);
      const double north = 360 * u01(rng);
      NodeCost node;
      MakeNodeCost(c, polar, 1.0, north, ArcModel::kHull, &node);
      const exact::Hull ref = exact::HullAt(raw, c.tws_kn);
      for (int j = 0; j < 24; ++j) {
        const double brg = 15.0 * j + 3.0;
        const ArcSailing s =
            SailArc(node, 10.0, brg, std::sin(DegToRad(brg)), std::cos(DegToRad(brg)));
        // The exact answer in the wind's frame: x towards the wind, y 90 degrees clockwise.
        const double psi = Wrap360(c.twd_deg - north);
        const double beta = brg - psi;
        const double towards = DegToRad(c.current_towards_deg - north - psi);
        const double best =
            ref.BestAlong(beta, c.current_kn * std::cos(towards), c.current_kn * std::sin(towards));
        ++cases;
        // Never faster than the exact best.
        EXPECT_LE(s.sog_kn, best * (1 + 2e-4) + 1e-9) << name << " " << trial << " " << j;
        // Where the best direction through the water is within 90 degrees of the course (the
        // kernel's range), the kernel finds it.
        const double b = DegToRad(beta);
        const double v_along = best - c.current_kn * std::cos(towards - b);
        if (best < 0.05 || v_along < 0.02 * best) {
          beyond += best >= 0.05;
          continue;
        }
        ASSERT_TRUE(s.feasible) << name << " tws " << c.tws_kn << " twd " << c.twd_deg
                                << " current " << c.current_kn << " towards "
                                << c.current_towards_deg << " north " << north << " brg " << brg
                                << " best " << best;
        ++feasible;
        worst = std::max(worst, std::fabs(s.sog_kn - best) / best);
        EXPECT_NEAR(s.sog_kn, best, 2e-3 * best) << name << " " << trial << " " << j;
      }
    }
  }
  std::printf(
      "hull with current: %d of %d arcs compared, worst relative SOG error %.2e; %d "
      "need a direction more than 90 degrees off the course\n",
      feasible, cases, worst, beyond);
  EXPECT_GT(feasible, cases * 3 / 4);
}

TEST(PolarHull, VectorLoopMatchesTheScalarArc) {
  const Polar polar = Shipped("boeck-v2");
  std::mt19937_64 rng(5);
  std::uniform_real_distribution<double> u01(0, 1);
  const int m = 150;
  std::vector<double> d(m), brg(m), sb(m), cb(m);
  for (int j = 0; j < m; ++j) {
    d[j] = 5 + 20 * u01(rng);
    brg[j] = 360 * u01(rng);
    sb[j] = std::sin(DegToRad(brg[j]));
    cb[j] = std::cos(DegToRad(brg[j]));
  }
  for (int trial = 0; trial < 100; ++trial) {
    NodeConditions c;
    c.tws_kn = 20 * u01(rng);
    c.twd_deg = 360 * u01(rng);
    c.has_current = trial % 2 == 1;
    c.current_kn = c.has_current ? 3 * u01(rng) : 0;
    c.current_towards_deg = 360 * u01(rng);
    NodeCost node;
    MakeNodeCost(c, polar, 0.5 + u01(rng), 360 * u01(rng), ArcModel::kHull, &node);
    std::vector<double> f(m, std::numeric_limits<double>::infinity());
    std::vector<int64_t> pred(m, -7);
    const int64_t no_speed = RelaxArcs(node, 50.0, 3, d.data(), brg.data(), sb.data(), cb.data(), m,
                                       f.data(), pred.data());
    int64_t expected = 0;
    for (int j = 0; j < m; ++j) {
      const ArcSailing s = SailArc(node, d[j], brg[j], sb[j], cb[j]);
      expected += !s.feasible;
      if (s.feasible) {
        EXPECT_EQ(f[j], 50.0 + s.hours) << trial << " " << j;
        EXPECT_EQ(pred[j], 3);
      } else {
        EXPECT_TRUE(std::isinf(f[j]));
      }
    }
    EXPECT_EQ(no_speed, expected);
  }
}

// The paired kernel (a node's arcs out and, mirrored, in: one pass over 2 m lanes) against two
// ArcHours calls and the scalar arc, bit for bit, for every width up to past two blocks (the
// four-arc groups of the table lookup and their tails).
TEST(PolarHull, PairedLoopMatchesTheScalarArc) {
  const Polar polar = Shipped("boeck-v2");
  std::mt19937_64 rng(11);
  std::uniform_real_distribution<double> u01(0, 1);
  for (int m = 1; m <= 140; m += (m < 12 ? 1 : 7)) {
    std::vector<double> d(m), sb(m), brg_a(m), cb_a(m), brg_b(m), cb_b(m);
    for (int j = 0; j < m; ++j) {
      d[j] = 5 + 20 * u01(rng);
      brg_a[j] = 360 * u01(rng);
      brg_b[j] = 360 * u01(rng);
      sb[j] = std::sin(DegToRad(brg_a[j]));
      cb_a[j] = std::cos(DegToRad(brg_a[j]));
      cb_b[j] = std::cos(DegToRad(brg_b[j]));
    }
    if (m > 2) brg_a[1] = 0, brg_b[2] = 180;  // both ends of the table
    NodeConditions c;
    c.tws_kn = 25 * u01(rng);
    c.twd_deg = 360 * u01(rng);
    NodeCost node;
    MakeNodeCost(c, polar, 0.5 + u01(rng), 360 * u01(rng), ArcModel::kHull, &node);
    std::vector<double> ha(m), hb(m), ra(m), rb(m);
    int64_t none[2] = {-1, -1};
    ArcHoursPair(node, d.data(), sb.data(), brg_a.data(), cb_a.data(), ha.data(), brg_b.data(),
                 cb_b.data(), hb.data(), m, none);
    EXPECT_EQ(none[0],
              ArcHours(node, d.data(), brg_a.data(), sb.data(), cb_a.data(), m, ra.data()));
    EXPECT_EQ(none[1],
              ArcHours(node, d.data(), brg_b.data(), sb.data(), cb_b.data(), m, rb.data()));
    for (int j = 0; j < m; ++j) {
      const ArcSailing sa = SailArc(node, d[j], brg_a[j], sb[j], cb_a[j]);
      const ArcSailing sbb = SailArc(node, d[j], brg_b[j], sb[j], cb_b[j]);
      EXPECT_EQ(ha[j], ra[j]) << m << " " << j;
      EXPECT_EQ(hb[j], rb[j]) << m << " " << j;
      EXPECT_EQ(ha[j], sa.hours) << m << " " << j;
      EXPECT_EQ(hb[j], sbb.hours) << m << " " << j;
    }
  }
}

// BlendAtTws finds the two tables around a TWS from a bucket index: the same tables and weights
// as a binary search over the TWS list, at every table's TWS, just beside it, between tables,
// below 0 and above the last, for the shipped polars and one with uneven TWS columns.
TEST(PolarHull, BlendAtTwsFindsTheTablesABinarySearchFinds) {
  std::vector<Polar> polars;
  for (const char* name : kShipped) polars.push_back(Shipped(name));
  polars.push_back(*Polar::Create("uneven", {40, 90, 180}, {0.5, 0.75, 9, 40},
                                  {1, 2, 3, 4, 5, 6, 7, 8, 9, 10, 11, 12}));
  std::mt19937 rng(11);
  std::uniform_real_distribution<double> u01(0, 1);
  for (const Polar& polar : polars) {
    const PolarHull& hull = polar.hull();
    const std::vector<double>& tws = hull.tws_kn();
    std::vector<double> probes = {-1, 0, 1e-300, tws.back(), tws.back() + 1, 1e6};
    for (double t : tws) {
      probes.insert(probes.end(), {t, std::nextafter(t, -1.0), std::nextafter(t, 1e9)});
    }
    for (int i = 0; i < 2000; ++i) probes.push_back(1.1 * tws.back() * u01(rng));
    for (double t : probes) {
      // The bracket by binary search (what Bracket did before the index).
      const double c = t > 0 ? t : 0.0;
      size_t k = tws.size() - 2;
      double w = 1.0;
      if (c < tws.back()) {
        const size_t hi = size_t(std::upper_bound(tws.begin(), tws.end(), c) - tws.begin());
        k = hi - 1;
        w = (c - tws[hi - 1]) / (tws[hi] - tws[hi - 1]);
      }
      const PolarHull::Blend blend = hull.BlendAtTws(t, 0.7);
      EXPECT_EQ(blend.a, hull.table(k)) << polar.name() << " " << t;
      EXPECT_EQ(blend.b, hull.table(k + 1)) << polar.name() << " " << t;
      EXPECT_EQ(blend.weight_a, 0.7 * (1 - w)) << polar.name() << " " << t;
      EXPECT_EQ(blend.weight_b, 0.7 * w) << polar.name() << " " << t;
    }
  }
}

}  // namespace
}  // namespace wxroute
