// The earliest-arrival solver against analytical routes (docs/paper-method.md §2-3).
#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <map>
#include <random>

#include "core/common/units.h"
#include "core/cost/arc_cost.h"
#include "core/cost/wave_factor.h"
#include "core/solver/earliest_arrival.h"
#include "core/solver/isochrones.h"
#include "core/weather/gridded_weather.h"
#include "tests/grid_test_support.h"

namespace wxroute {
namespace {

// A polar with the same speed at every angle and wind speed.
Polar ConstantPolar(double kn, double first_twa = 0) {
  std::vector<double> twa = {first_twa, 180}, tws = {0, 40};
  return *Polar::Create("constant", twa, tws, {kn, kn, kn, kn});
}

using testing_support::BuildGrid;

constexpr Lattice kBothLattices[] = {Lattice::kPaper, Lattice::kConverging};

RouteSolution Solve(const RouteGrid& g, const Polar& p, const WeatherSource& w, SolveOptions o = {},
                    double t0 = 0) {
  auto r = SolveOnGrid(g, p, w, t0, o, nullptr);
  EXPECT_TRUE(r.ok()) << r.status();
  return r.ok() ? *r : RouteSolution{};
}

const LatLon kEq0{0, 0}, kEq10{0, 10};  // along the equator: the track bears 090 everywhere

TEST(Analytical, ConstantSpeedGivesDistanceOverSpeed) {
  const Polar polar = ConstantPolar(6);
  const UniformWeather wind(12, 45, std::nullopt, 0, 0);
  for (auto [a, b, lattice] :
       {std::tuple{kEq0, kEq10, Lattice::kPaper},
        std::tuple{LatLon{-13.917, -171.75}, LatLon{-17.53, -149.83}, Lattice::kPaper},
        std::tuple{LatLon{-18.14, 178.44}, LatLon{-21.21, -175.15}, Lattice::kPaper},
        std::tuple{kEq0, kEq10, Lattice::kConverging},
        std::tuple{LatLon{-18.14, 178.44}, LatLon{-21.21, -175.15}, Lattice::kConverging}}) {
    // The straight course is a row of both lattices.
    auto g = BuildGrid(a, b, 10, std::nullopt, lattice);
    const RouteSolution r = Solve(*g, polar, wind);
    ASSERT_TRUE(r.reachable);
    const double d = HaversineNm(a, b);
    EXPECT_NEAR(r.voyage_hours, d / 6, 1e-6 * d / 6);
    EXPECT_NEAR(r.distance_nm, d, 1e-6 * d);
    EXPECT_EQ(r.waypoints.size(), size_t(g->ranks()) + 2);
    EXPECT_EQ(r.stats.infeasible.no_speed, 0);
    EXPECT_EQ(r.stats.infeasible.no_data, 0);
  }
}

TEST(Analytical, PerformanceScaleAndWaveFactorScaleTheSpeed) {
  const Polar polar = ConstantPolar(6);
  auto g = BuildGrid(kEq0, kEq10, 20);
  const double d = HaversineNm(kEq0, kEq10);
  SolveOptions half;
  half.performance_scale = 0.5;
  EXPECT_NEAR(Solve(*g, polar, UniformWeather(12, 45, std::nullopt, 0, 0), half).voyage_hours,
              d / 3, 1e-6 * d / 3);
  // Hs 2.3 m keeps 94 % of the speed (docs/paper-method.md §3 item 5).
  EXPECT_NEAR(Solve(*g, polar, UniformWeather(12, 45, 2.3, 0, 0)).voyage_hours, d / (6 * 0.94),
              1e-6 * d / 6);
  SolveOptions no_waves;
  no_waves.use_waves = false;
  EXPECT_NEAR(Solve(*g, polar, UniformWeather(12, 45, 2.3, 0, 0), no_waves).voyage_hours, d / 6,
              1e-6 * d / 6);
  SolveOptions bad;
  bad.performance_scale = 0;
  auto r = SolveOnGrid(*g, polar, UniformWeather(12, 45, std::nullopt, 0, 0), 0, bad, nullptr);
  EXPECT_EQ(r.status().code(), absl::StatusCode::kInvalidArgument);
  EXPECT_THAT(r.status().message(), testing::HasSubstr("must be a number > 0"));
}

TEST(Analytical, CurrentAlongTheTrack) {
  const Polar polar = ConstantPolar(6);
  auto g = BuildGrid(kEq0, kEq10, 10);
  const double d = HaversineNm(kEq0, kEq10);
  const double c = 1.5;
  // Towards the east, with the track.
  const RouteSolution with =
      Solve(*g, polar, UniformWeather(12, 45, std::nullopt, c / kKnotsPerMps, 0));
  EXPECT_NEAR(with.voyage_hours, d / (6 + c), 1e-6 * d / 6);
  // Against it.
  const RouteSolution against =
      Solve(*g, polar, UniformWeather(12, 45, std::nullopt, -c / kKnotsPerMps, 0));
  EXPECT_NEAR(against.voyage_hours, d / (6 - c), 1e-6 * d / 6);
  SolveOptions no_currents;
  no_currents.use_currents = false;
  EXPECT_NEAR(
      Solve(*g, polar, UniformWeather(12, 45, std::nullopt, c / kKnotsPerMps, 0), no_currents)
          .voyage_hours,
      d / 6, 1e-6 * d / 6);
}

TEST(Analytical, CurrentAcrossTheTrack) {
  for (Lattice lattice : kBothLattices) {
    const Polar polar = ConstantPolar(6);
    auto g = BuildGrid(kEq0, kEq10, 10, std::nullopt, lattice);
    const double d = HaversineNm(kEq0, kEq10);
    const double c = 2.0;
    const RouteSolution r =
        Solve(*g, polar, UniformWeather(12, 45, std::nullopt, 0, c / kKnotsPerMps));
    ASSERT_TRUE(r.reachable);
    EXPECT_NEAR(r.voyage_hours, d / std::sqrt(36 - c * c), 1e-6 * d / 6);
    // The boat heads into the current (south of east) to hold the course.
    const Waypoint& w = r.waypoints[1];
    EXPECT_NEAR(w.heading_deg, 90 + RadToDeg(std::asin(c / 6)), 1e-4);
    EXPECT_NEAR(w.cog_deg, 90, 1e-6);
    EXPECT_NEAR(w.stw_kn, 6, 1e-12);
    // The hull's heading steps are single precision (core/cost/arc_cost.cc): 1e-7 relative.
    EXPECT_NEAR(w.sog_kn, std::sqrt(36 - c * c), 1e-6);
    EXPECT_NEAR(w.current_kn, c, 1e-9);
    EXPECT_NEAR(w.current_towards_deg, 0, 1e-9);
  }
}

TEST(Analytical, WindIsRelativeToTheWater) {
  // 10 kn of wind from the east over 2 kn of current towards the west: the water-relative wind
  // is 8 kn. A polar whose speed is TWS/2 then sails at 4 kn through the water.
  const Polar polar = *Polar::Create("half-tws", {0, 180}, {0, 40}, {0, 20, 0, 20});
  auto g = BuildGrid(kEq0, kEq10, 20);
  const RouteSolution r =
      Solve(*g, polar, UniformWeather(10, 90, std::nullopt, -2 / kKnotsPerMps, 0));
  ASSERT_TRUE(r.reachable);
  EXPECT_NEAR(r.waypoints[1].tws_kn, 8, 1e-9);
  EXPECT_NEAR(r.waypoints[1].twd_deg, 90, 1e-9);
  EXPECT_NEAR(r.waypoints[1].stw_kn, 4, 1e-9);
  const double d = HaversineNm(kEq0, kEq10);
  EXPECT_NEAR(r.voyage_hours, d / (4 - 2), 1e-6 * d);
}

TEST(Analytical, AllHeadWindGivesNoRoute) {
  // A vessel that can only sail with the wind abaft the beam (TWA >= 95) against a head wind.
  const Polar polar = ConstantPolar(6, 95);
  auto g = BuildGrid(kEq0, kEq10, 20);
  const RouteSolution r = Solve(*g, polar, UniformWeather(15, 90, std::nullopt, 0, 0));
  EXPECT_FALSE(r.reachable);
  EXPECT_TRUE(std::isinf(r.voyage_hours));
  EXPECT_TRUE(r.waypoints.empty());
  EXPECT_GT(r.stats.infeasible.no_speed, 0);
  EXPECT_EQ(r.stats.infeasible.no_data, 0);
}

GriddedField UniformWindField(std::vector<double> times, std::vector<double> tws_kn,
                              double from_deg) {
  LatLonGrid g{-10, 1, 21, -5, 1, 21};
  std::vector<float> v;
  for (size_t t = 0; t < times.size(); ++t) {
    double u = 0, vv = 0;
    WindComponentsFromSpeedDirection(tws_kn[t], from_deg, &u, &vv);
    for (int c = 0; c < 2; ++c)
      for (int i = 0; i < g.nlat * g.nlon; ++i) v.push_back(static_cast<float>(c == 0 ? u : vv));
  }
  return *GriddedField::Create("wind", g, times, 2, v);
}

TEST(Analytical, WeatherEndingBeforeArrivalGivesNoData) {
  const Polar polar = ConstantPolar(6);
  auto weather = *GriddedWeather::Create("24 h", UniformWindField({0, 24}, {10, 10}, 270),
                                         std::nullopt, std::nullopt);
  auto g = BuildGrid(kEq0, kEq10, 20);  // 600 nm at 6 kn: 100 h, far beyond 24 h
  const RouteSolution r = Solve(*g, polar, weather);
  EXPECT_FALSE(r.reachable);
  EXPECT_GT(r.stats.infeasible.no_data, 0);
  // A departure outside the coverage is an error, not a silent answer.
  auto late = SolveOnGrid(*g, polar, weather, 25, {}, nullptr);
  EXPECT_EQ(late.status().code(), absl::StatusCode::kOutOfRange);
  EXPECT_THAT(late.status().message(), testing::HasSubstr("outside the weather's time coverage"));
}

TEST(Analytical, ChangeOfWindIsFeltAtItsTime) {
  // Speed = TWS / 2 at every angle; the wind steps from 10 to 20 kn between 20.00 h and 20.01 h.
  const Polar polar = *Polar::Create("half-tws", {0, 180}, {0, 40}, {0, 20, 0, 20});
  auto weather =
      *GriddedWeather::Create("step", UniformWindField({0, 20, 20.01, 1000}, {10, 10, 20, 20}, 270),
                              std::nullopt, std::nullopt);
  auto g = BuildGrid(kEq0, kEq10, 10);
  SolveOptions start_node;  // the weather at each arc's start (with the trapezoid see below)
  start_node.arc_weather = ArcWeather::kStartNode;
  const RouteSolution r = Solve(*g, polar, weather, start_node);
  ASSERT_TRUE(r.reachable);
  // Every leg is D/(n+1) long; legs starting before 20 h go at 5 kn, later ones at 10 kn.
  const double leg = g->rank_spacing_nm();
  double t = 0;
  int slow_legs = 0;
  for (int k = 0; k <= g->ranks(); ++k) {
    const double speed = t < 20 ? 5 : 10;
    slow_legs += speed == 5;
    t += leg / speed;
  }
  EXPECT_EQ(slow_legs, 11);  // 11 legs of 1.97 h reach 21.7 h
  // Winds are stored as float m/s: 1e-6 relative.
  EXPECT_NEAR(r.voyage_hours, t, 1e-6 * t);
  for (const Waypoint& w : r.waypoints) {
    if (!std::isfinite(w.stw_kn)) continue;
    EXPECT_NEAR(w.stw_kn, w.time_hours < 20 ? 5.0 : 10.0, 1e-5) << w.time_hours;
  }
}

// A wind that freshens linearly in time, 10 kn at 0 h to 20 kn at 100 h, and a boat that sails
// TWS / 2 at every angle along the equator: the straight course is optimal and
// 0.5 (10 T + 0.1 T^2 / 2) = D gives T exactly. The lattice holds that course exactly, so the
// error is the arcs' time discretisation alone: first order with the start node's weather,
// second order with the trapezoid.
TEST(Analytical, FresheningWindConvergesAtTheSchemesOrder) {
  const Polar polar = *Polar::Create("half-tws", {0, 180}, {0, 40}, {0, 20, 0, 20});
  auto weather =
      *GriddedWeather::Create("freshening", UniformWindField({0, 100, 1000}, {10, 20, 110}, 270),
                              std::nullopt, std::nullopt);
  const double d = HaversineNm(kEq0, kEq10);
  // 0.025 T^2 + 5 T - D = 0.
  const double exact = (-5 + std::sqrt(25 + 0.1 * d)) / 0.05;
  const std::vector<double> dns = {20, 10, 5, 2.5};
  std::map<ArcWeather, std::vector<double>> errors;
  for (ArcWeather scheme : {ArcWeather::kStartNode, ArcWeather::kTrapezoid}) {
    SolveOptions o;
    o.arc_weather = scheme;
    for (double dn : dns) {
      for (Lattice lattice : kBothLattices) {
        auto g = BuildGrid(kEq0, kEq10, dn, 60.0, lattice);
        const RouteSolution r = Solve(*g, polar, weather, o);
        ASSERT_TRUE(r.reachable);
        const double err = (r.voyage_hours - exact) / exact;
        if (lattice == Lattice::kConverging) errors[scheme].push_back(err);
        std::printf("[ freshening ] %-9s %-10s d_n %5.2f: %.6f h (exact %.6f h), error %+.2e\n",
                    ArcWeatherName(scheme), LatticeName(lattice), dn, r.voyage_hours, exact, err);
      }
    }
  }
  const auto& start = errors[ArcWeather::kStartNode];
  const auto& trap = errors[ArcWeather::kTrapezoid];
  for (size_t i = 1; i < dns.size(); ++i) {
    const double order_start = std::log(start[i - 1] / start[i]) / std::log(2.0);
    const double order_trap = std::log(std::fabs(trap[i - 1] / trap[i])) / std::log(2.0);
    std::printf("[ freshening ] observed order %.4g -> %.4g nm: start %.2f, trapezoid %.2f\n",
                dns[i - 1], dns[i], order_start, order_trap);
    // Measured: start 0.99, 0.99, 1.00; trapezoid 1.93, 1.96, 1.98 (errors +7.7e-3 .. +9.8e-4
    // against -8.2e-5 .. -1.4e-6 at d_n 20 .. 2.5).
    EXPECT_NEAR(order_start, 1.0, 0.1) << dns[i];
    EXPECT_NEAR(order_trap, 2.0, 0.2) << dns[i];
  }
  for (size_t i = 0; i < dns.size(); ++i) {
    EXPECT_GT(start[i], 0) << "the start node's wind is the lightest of the arc";
    EXPECT_LT(std::fabs(trap[i]), 0.02 * start[i]) << dns[i];
  }
  EXPECT_LT(std::fabs(trap[2]), 1e-5);  // d_n 5
}

// The trapezoid's labels, waypoints and leg descriptions agree: each leg's hours (leg / SOG)
// is the difference of its waypoints' times, on both lattices, with a current and a wind that
// vary in space and time.
TEST(Solver, TrapezoidWaypointsMatchTheLabels) {
  std::vector<double> times;
  std::vector<double> tws;
  for (int t = 0; t <= 400; t += 6) {
    times.push_back(t);
    tws.push_back(8 + 4 * std::sin(t / 30.0));
  }
  const Polar p2 = *Polar::Create("tws", {0, 40, 90, 180}, {0, 20}, {0, 0, 0, 8, 0, 12, 0, 9});
  auto weather = *GriddedWeather::Create("varying", UniformWindField(times, tws, 200), std::nullopt,
                                         std::nullopt);
  for (Lattice lattice : kBothLattices) {
    auto g = BuildGrid({0, 0}, {3, 5}, 10, std::nullopt, lattice);
    const RouteSolution r = Solve(*g, p2, weather);
    ASSERT_TRUE(r.reachable);
    ASSERT_EQ(r.waypoints.size(), size_t(g->ranks()) + 2);
    EXPECT_DOUBLE_EQ(r.waypoints.back().time_hours - r.waypoints.front().time_hours,
                     r.voyage_hours);
    for (size_t i = 0; i + 1 < r.waypoints.size(); ++i) {
      const Waypoint& w = r.waypoints[i];
      const double dt = r.waypoints[i + 1].time_hours - w.time_hours;
      EXPECT_NEAR(w.leg_nm / w.sog_kn, dt, 1e-9 * dt) << LatticeName(lattice) << " leg " << i;
    }
  }
}

// The arrival bearings the trapezoid takes from the reversed arcs (the lattice's mirror
// symmetry) are the great circle's.
TEST(Solver, ArrivalBearingsFromTheMirrorAreTheGreatCircles) {
  for (Lattice lattice : kBothLattices) {
    auto g = BuildGrid({-13.917, -171.75}, {-17.53, -149.83}, 20, 200.0, lattice);
    const int m = g->nodes_per_rank();
    for (int i = 0; i < m; i += 7) {
      for (int j = g->arc_lo(i); j <= g->arc_hi(i); j += 3) {
        const RouteGrid::Arc reverse = g->arc(j, i);
        double mirrored = 180.0 - reverse.frame_bearing_deg;
        const double true_arrival =
            Wrap360(InitialBearingDeg(g->node(1, j), g->node(0, i)) + 180.0);
        EXPECT_NEAR(Wrap180(mirrored + g->north_offset_deg(1, j) - true_arrival), 0, 1e-7)
            << i << " -> " << j;
        EXPECT_NEAR(g->arc(i, j).distance_nm, reverse.distance_nm, 1e-9);
      }
      // S -> node i of rank 1 mirrors node i of rank n -> F.
      const double mirrored = 180.0 - g->finish_arc(i).frame_bearing_deg;
      const double true_arrival = Wrap360(InitialBearingDeg(g->node(0, i), g->start()) + 180.0);
      EXPECT_NEAR(Wrap180(mirrored + g->north_offset_deg(0, i) - true_arrival), 0, 1e-7) << i;
    }
  }
}

TEST(Kernel, VectorLoopMatchesTheScalarArcExactly) {
  // Random nodes with and without current on a real grid and a real-shaped polar.
  const Polar polar =
      *Polar::Create("boeck-like", {0, 60, 75, 90, 110, 120, 150, 170},
                     {0, 5.83, 7.78, 9.72, 11.66, 13.6, 15.55, 17.5},
                     {0, 0,   0,   0,   0,   0,   0,   0,    0, 2.5, 3.3, 3.9, 4.9, 5.4, 6.4, 7.6,
                      0, 3.1, 3.9, 4.9, 5.8, 6.8, 8.0, 8.7,  0, 3.9, 4.9, 5.8, 7.0, 8.1, 9.1, 10.1,
                      0, 3.9, 5.1, 6.2, 7.6, 8.7, 9.7, 10.7, 0, 3.7, 4.9, 6.0, 7.3, 8.4, 9.5, 10.4,
                      0, 2.9, 3.9, 4.9, 5.8, 6.8, 7.8, 8.7,  0, 2.3, 3.1, 3.9, 4.7, 5.4, 6.2, 7.0});
  // Whole rows (paper) and the cone's rows, which start anywhere and have any length.
  for (Lattice lattice : kBothLattices) {
    auto g = BuildGrid({-13.917, -171.75}, {-17.53, -149.83}, 20, std::nullopt, lattice);
    const int m = g->nodes_per_rank();
    std::mt19937_64 rng(42);
    std::uniform_real_distribution<double> u01(0, 1);
    for (int trial = 0; trial < 200; ++trial) {
      NodeConditions c;
      c.tws_kn = 20 * u01(rng);
      c.twd_deg = 360 * u01(rng);
      c.wave_factor = 0.6 + 0.4 * u01(rng);
      c.has_current = trial % 2 == 1;
      c.current_kn = c.has_current ? 3 * u01(rng) : 0;
      c.current_towards_deg = 360 * u01(rng);
      NodeCost node;
      MakeNodeCost(c, polar, 0.5 + u01(rng), 360 * u01(rng), ArcModel::kPaper, &node);
      const int i = trial < 4 ? (trial % 2 ? 0 : m - 1) : static_cast<int>(u01(rng) * m);
      const int lo = g->arc_lo(i), len = g->arc_width(i);
      std::vector<double> f(m, std::numeric_limits<double>::infinity());
      std::vector<int64_t> pred(m, -7);
      const int64_t no_speed = RelaxArcs(node, 100.0, i, g->arc_distance_nm(i),
                                         g->arc_frame_bearing_deg(i), g->arc_frame_bearing_sin(i),
                                         g->arc_frame_bearing_cos(i), len, &f[lo], &pred[lo]);
      int64_t expected_no_speed = 0;
      for (int j = 0; j < m; ++j) {
        if (!g->HasArc(i, j)) {
          EXPECT_TRUE(std::isinf(f[j]));  // nothing written outside the row's range
          EXPECT_EQ(pred[j], -7);
          continue;
        }
        const RouteGrid::Arc arc = g->arc(i, j);
        const ArcSailing s = SailArc(node, arc.distance_nm, arc.frame_bearing_deg,
                                     arc.frame_bearing_sin, arc.frame_bearing_cos);
        expected_no_speed += !s.feasible;
        if (s.feasible) {
          EXPECT_EQ(f[j], 100.0 + s.hours) << trial << " " << j;
          EXPECT_EQ(pred[j], i);
          // The heading holds the course: no velocity across the arc (to the fixed point's
          // precision).
          const double across =
              s.stw_kn * std::sin(DegToRad(s.heading_frame_deg - arc.frame_bearing_deg)) +
              node.current_x_kn * arc.frame_bearing_cos - node.current_y_kn * arc.frame_bearing_sin;
          EXPECT_NEAR(across, 0.0, 0.02 * c.current_kn + 1e-9) << trial << " " << j;
        } else {
          EXPECT_TRUE(std::isinf(f[j]));
          EXPECT_EQ(pred[j], -7);
        }
      }
      EXPECT_EQ(no_speed, expected_no_speed);
    }
  }
}

TEST(Solver, ThreadsGiveTheSameAnswerAsOne) {
  std::vector<double> times;
  std::vector<double> tws;
  for (int t = 0; t <= 400; t += 6) {
    times.push_back(t);
    tws.push_back(8 + 4 * std::sin(t / 30.0));
  }
  // A polar that depends on TWS so the answer depends on the weather's timing.
  const Polar p2 = *Polar::Create("tws", {0, 40, 90, 180}, {0, 20}, {0, 0, 0, 8, 0, 12, 0, 9});
  auto weather = *GriddedWeather::Create("varying", UniformWindField(times, tws, 200), std::nullopt,
                                         std::nullopt);
  for (Lattice lattice : kBothLattices) {
    for (ArcWeather scheme : {ArcWeather::kTrapezoid, ArcWeather::kStartNode}) {
      auto g = BuildGrid({0, 0}, {3, 5}, 10, std::nullopt, lattice);
      SolveOptions one, two;
      one.arc_weather = two.arc_weather = scheme;
      two.threads = 2;
      SolveOptions three;
      three.arc_weather = scheme;
      three.threads = 3;
      const RouteSolution a = Solve(*g, p2, weather, one);
      const RouteSolution b = Solve(*g, p2, weather, two);
      const RouteSolution c = Solve(*g, p2, weather, three);
      ASSERT_TRUE(a.reachable);
      for (const RouteSolution* x : {&b, &c}) {  // 2 and 3 threads, each against 1
        EXPECT_EQ(a.voyage_hours, x->voyage_hours);
        EXPECT_EQ(a.stats.arcs_evaluated, x->stats.arcs_evaluated);
        EXPECT_EQ(a.stats.infeasible.no_speed, x->stats.infeasible.no_speed);
        ASSERT_EQ(a.waypoints.size(), x->waypoints.size());
        for (size_t i = 0; i < a.waypoints.size(); ++i) {
          EXPECT_EQ(a.waypoints[i].position.lat_deg, x->waypoints[i].position.lat_deg);
          EXPECT_EQ(a.waypoints[i].position.lon_deg, x->waypoints[i].position.lon_deg);
          EXPECT_EQ(a.waypoints[i].time_hours, x->waypoints[i].time_hours);
        }
      }
    }
  }
}

TEST(Solver, ConvergingLatticeArcsAndPathFollowTheCone) {
  // Every arc the solver evaluates is a cone arc; every leg of the path is one too.
  const Polar p2 = *Polar::Create("tws", {0, 40, 90, 180}, {0, 20}, {0, 0, 0, 8, 0, 12, 0, 9});
  const UniformWeather wind(12, 80, std::nullopt, 0, 0);  // close-hauled along the track
  auto g = BuildGrid(kEq0, kEq10, 10, 60.0, Lattice::kConverging);
  const RouteSolution r = Solve(*g, p2, wind);
  ASSERT_TRUE(r.reachable);
  EXPECT_EQ(r.stats.arcs_in_grid, g->arc_count());
  // S reaches every node of rank 1 here, so every arc is evaluated.
  EXPECT_EQ(r.stats.arcs_evaluated, g->arc_count());
  // The wind is 10 degrees off the track's bow: the boat beats at >= 40 degrees TWA, so the
  // path tacks within the cone and is slower than the straight distance at 8 kn.
  EXPECT_GT(r.voyage_hours, HaversineNm(kEq0, kEq10) / 12);
  const double max_off = std::tan(DegToRad(kConeMaxDeg)) * g->rank_spacing_nm();
  for (size_t i = 0; i + 1 < r.waypoints.size(); ++i) {
    const double across =
        DegToRad(r.waypoints[i + 1].position.lat_deg - r.waypoints[i].position.lat_deg) *
        kEarthRadiusNm;
    EXPECT_LE(std::fabs(across), max_off + 1e-6) << i;
    EXPECT_GE(std::fabs(Wrap180(r.waypoints[i].cog_deg - 90)), 0.0);
  }
}

TEST(Solver, CancellationStopsTheSolve) {
  const Polar polar = ConstantPolar(6);
  auto g = BuildGrid(kEq0, kEq10, 10);
  CancelToken token;
  token.Cancel();
  const UniformWeather w(12, 45, std::nullopt, 0, 0);
  for (int threads : {1, 2}) {
    SolveOptions o;
    o.threads = threads;
    auto r = SolveOnGrid(*g, polar, w, 0, o, &token);
    EXPECT_EQ(r.status().code(), absl::StatusCode::kCancelled);
  }
  SolveOptions bad;
  bad.threads = 0;
  EXPECT_EQ(SolveOnGrid(*g, polar, w, 0, bad, nullptr).status().code(),
            absl::StatusCode::kInvalidArgument);
}

// Zermelo's problem in a linear shear: 6 kn through the water at every heading, an eastward
// current u = a y (y north of the equator, nm), from (0, 0) to (0, 5) along the equator. The
// extremal heads north of east to pick up the current and comes back; with the heading theta
// from east, Zermelo's navigation formula for u = u(y) gives d(theta)/dt = -a cos^2(theta).
// Shooting: integrate the extremal from the initial heading theta0 (RK4) until it is back on
// the equator, and bisect theta0 until it ends at the finish. The sphere is replaced by the
// plane x = R lon, y = R lat, which changes the times by about (y_max / R)^2 / 3 (5e-5 here).
struct ZermeloExtremal {
  double theta0 = 0, hours = 0, y_max_nm = 0;
};

ZermeloExtremal ShootZermelo(double speed_kn, double a_per_hour, double distance_nm) {
  auto shoot = [&](double theta0, double* x_end, double* t_end, double* y_max) {
    // State (x, y, theta); the extremal is back on y = 0 when theta = -theta0.
    double x = 0, y = 0, th = theta0, t = 0;
    const int steps = 20000;
    const double dt = 2 * std::tan(theta0) / a_per_hour / steps;  // the time to theta = -theta0
    auto f = [&](double yy, double tt, double* dx, double* dy, double* dth) {
      *dx = speed_kn * std::cos(tt) + a_per_hour * yy;
      *dy = speed_kn * std::sin(tt);
      *dth = -a_per_hour * std::cos(tt) * std::cos(tt);
    };
    *y_max = 0;
    for (int i = 0; i < steps; ++i) {
      double k1x, k1y, k1t, k2x, k2y, k2t, k3x, k3y, k3t, k4x, k4y, k4t;
      f(y, th, &k1x, &k1y, &k1t);
      f(y + dt / 2 * k1y, th + dt / 2 * k1t, &k2x, &k2y, &k2t);
      f(y + dt / 2 * k2y, th + dt / 2 * k2t, &k3x, &k3y, &k3t);
      f(y + dt * k3y, th + dt * k3t, &k4x, &k4y, &k4t);
      x += dt / 6 * (k1x + 2 * k2x + 2 * k3x + k4x);
      y += dt / 6 * (k1y + 2 * k2y + 2 * k3y + k4y);
      th += dt / 6 * (k1t + 2 * k2t + 2 * k3t + k4t);
      t += dt;
      *y_max = std::max(*y_max, y);
    }
    *x_end = x;
    *t_end = t;
    return y;  // ~0: back on the equator
  };
  double lo = 1e-6, hi = 1.4;
  ZermeloExtremal e;
  for (int it = 0; it < 60; ++it) {
    const double mid = 0.5 * (lo + hi);
    double x, t, ym;
    shoot(mid, &x, &t, &ym);
    (x < distance_nm ? lo : hi) = mid;
  }
  e.theta0 = 0.5 * (lo + hi);
  double x;
  const double y_end = shoot(e.theta0, &x, &e.hours, &e.y_max_nm);
  EXPECT_NEAR(y_end, 0, 1e-6);
  EXPECT_NEAR(x, distance_nm, 1e-6);
  return e;
}

// Currents u = a y towards the east (stored in m/s), no waves, a 10 kn northerly wind.
GriddedWeather ShearCurrent(double a_per_hour) {
  LatLonGrid g{-3, 0.5, 13, -1, 1, 8};
  std::vector<double> times = {0, 1000};
  std::vector<float> wind, current;
  for (size_t t = 0; t < times.size(); ++t) {
    double u = 0, v = 0;
    WindComponentsFromSpeedDirection(10, 0, &u, &v);
    for (int c = 0; c < 2; ++c) {
      for (int r = 0; r < g.nlat; ++r) {
        const double y_nm = DegToRad(g.lat0_deg + r * g.dlat_deg) * kEarthRadiusNm;
        for (int q = 0; q < g.nlon; ++q) {
          wind.push_back(static_cast<float>(c == 0 ? u : v));
          current.push_back(static_cast<float>(c == 0 ? a_per_hour * y_nm / kKnotsPerMps : 0.0));
        }
      }
    }
  }
  return *GriddedWeather::Create("shear", *GriddedField::Create("wind", g, times, 2, wind),
                                 std::nullopt,
                                 *GriddedField::Create("current", g, times, 2, current));
}

TEST(Convergence, ZermeloShearConvergesOnTheConvergingLatticeOnly) {
  const double a = 0.03, v = 6;  // per hour; kn
  const LatLon s{0, 0}, f{0, 5};
  const double distance = HaversineNm(s, f);
  const ZermeloExtremal exact = ShootZermelo(v, a, distance);
  // The closed form of the same extremal: T = 2 tan(theta0) / a.
  EXPECT_NEAR(exact.hours, 2 * std::tan(exact.theta0) / a, 1e-9);
  EXPECT_LT(exact.hours, distance / v * 0.95);  // the straight course is 7 % slower
  const GriddedWeather weather = ShearCurrent(a);
  const Polar polar = ConstantPolar(v);
  std::printf("[ zermelo ] exact %.5f h (theta0 %.2f deg, y_max %.1f nm), straight %.5f h\n",
              exact.hours, RadToDeg(exact.theta0), exact.y_max_nm, distance / v);
  std::map<Lattice, std::vector<double>> errors;
  const std::vector<double> dns = {20, 10, 5, 2.5};
  for (Lattice lattice : kBothLattices) {
    for (double dn : dns) {
      auto g = BuildGrid(s, f, dn, 80.0, lattice);
      const RouteSolution r = Solve(*g, polar, weather);
      ASSERT_TRUE(r.reachable);
      const double err = (r.voyage_hours - exact.hours) / exact.hours;
      errors[lattice].push_back(err);
      std::printf("[ zermelo ] %-10s d_n %5.2f: %d x %d nodes, %lld arcs, %.5f h, error %+.4f %%\n",
                  LatticeName(lattice), dn, g->ranks(), g->nodes_per_rank(),
                  static_cast<long long>(g->arc_count()), r.voyage_hours, 100 * err);
    }
  }
  for (Lattice lattice : kBothLattices) {
    const auto& e = errors[lattice];
    for (size_t i = 1; i < e.size(); ++i) {
      std::printf("[ zermelo ] %-10s observed order %.5g -> %.5g nm: %.2f\n", LatticeName(lattice),
                  dns[i - 1], dns[i], std::log(std::fabs(e[i - 1] / e[i])) / std::log(2.0));
    }
  }
  // Measured: converging +0.58, +0.27, +0.125, +0.058 % (order 1.1 at every step); paper
  // +4.25, +3.99, +3.84, +3.79 % (order 0.09 falling to 0.02).
  const auto& conv = errors[Lattice::kConverging];
  const auto& paper = errors[Lattice::kPaper];
  for (size_t i = 0; i < conv.size(); ++i) {
    EXPECT_GT(conv[i], -2e-4) << "faster than the optimum (beyond the sphere's 5e-5): " << dns[i];
    if (i > 0) {
      EXPECT_GT(std::log(conv[i - 1] / conv[i]) / std::log(2.0), 0.8) << dns[i];
      EXPECT_GT(paper[i], 0.9 * paper[i - 1]) << "the paper's lattice no longer stalls";
    }
  }
  EXPECT_LT(conv.back(), 1e-3);
  EXPECT_GT(paper.back(), 0.03);
}

TEST(Convergence, ZermeloTrapezoidAgainstStartNodeWeather) {
  const double a = 0.03, v = 6;  // per hour; kn
  const LatLon s{0, 0}, f{0, 5};
  const ZermeloExtremal exact = ShootZermelo(v, a, HaversineNm(s, f));
  const GriddedWeather weather = ShearCurrent(a);
  const Polar polar = ConstantPolar(v);
  const std::vector<double> dns = {20, 10, 5, 2.5};
  std::map<ArcWeather, std::vector<double>> errors;
  for (ArcWeather scheme : {ArcWeather::kStartNode, ArcWeather::kTrapezoid}) {
    SolveOptions o;
    o.arc_weather = scheme;
    for (double dn : dns) {
      auto g = BuildGrid(s, f, dn, 80.0, Lattice::kConverging);
      const RouteSolution r = Solve(*g, polar, weather, o);
      ASSERT_TRUE(r.reachable);
      const double err = (r.voyage_hours - exact.hours) / exact.hours;
      errors[scheme].push_back(err);
      std::printf("[ zermelo ] %-9s d_n %5.2f: %.6f h, error %+.4f %%\n", ArcWeatherName(scheme),
                  dn, r.voyage_hours, 100 * err);
    }
  }
  for (ArcWeather scheme : {ArcWeather::kStartNode, ArcWeather::kTrapezoid}) {
    const auto& e = errors[scheme];
    for (size_t i = 1; i < e.size(); ++i) {
      std::printf("[ zermelo ] %-9s observed order %.5g -> %.5g nm: %.2f\n", ArcWeatherName(scheme),
                  dns[i - 1], dns[i], std::log(std::fabs(e[i - 1] / e[i])) / std::log(2.0));
    }
  }
}

TEST(Convergence, BeatingToWindwardNeedsHeadingsTheConvergingLatticeHas) {
  // The case: 6 kn at TWA >= 50 degrees and nothing closer, 10 kn on the nose, 600 nm
  // along the equator. Exact: tack at 50 degrees, D / (6 cos 50) = 155.68 h. Measured (no
  // tacking within arcs): paper +51.4, +47.5, +45.5 % at d_n 20, 10, 5 (its headings are 45
  // and 63.4 degrees); converging +16.3, +4.9, +3.2 % (the nearest lattice heading above 50
  // degrees, atan(j delta / rank spacing), closes in as 1/K ~ sqrt(d_n)).
  const Polar polar = *Polar::Create("50", {0, 49.999, 50, 180}, {0, 40}, {0, 0, 0, 0, 6, 6, 6, 6});
  const UniformWeather wind(10, 90, std::nullopt, 0, 0);
  const LatLon s{0, -140}, f{0, -130};
  const double exact = HaversineNm(s, f) / (6 * std::cos(DegToRad(50)));
  EXPECT_NEAR(exact, 155.68, 0.01);
  std::map<Lattice, double> at5;
  // Single-heading arcs: the lattice's headings alone (tacking within an arc would hide them).
  SolveOptions single;
  single.arc_model = ArcModel::kPaper;
  for (Lattice lattice : kBothLattices) {
    for (double dn : {10.0, 5.0}) {
      const RouteSolution r =
          Solve(*BuildGrid(s, f, dn, std::nullopt, lattice), polar, wind, single);
      ASSERT_TRUE(r.reachable);
      const double err = r.voyage_hours / exact - 1;
      std::printf("[ beat ] %-10s d_n %4.1f: %.2f h, %+.2f %%\n", LatticeName(lattice), dn,
                  r.voyage_hours, 100 * err);
      EXPECT_GT(err, -1e-9);  // never faster than the optimum
      at5[lattice] = err;
    }
  }
  EXPECT_GT(at5[Lattice::kPaper], 0.40);
  EXPECT_LT(at5[Lattice::kConverging], 0.05);
}

TEST(Solver, IsochronesOnBothLattices) {
  // Constant 6 kn: the line T hours out crosses the track 6 T nm from S, and nowhere lies
  // farther than 6 T nm from S (no lattice path is shorter than the great circle), up to the
  // linear interpolation between two nodes of a column.
  const Polar polar = ConstantPolar(6);
  const UniformWeather wind(12, 45, std::nullopt, 0, 0);
  for (Lattice lattice : kBothLattices) {
    auto g = BuildGrid(kEq0, kEq10, 10, 100.0, lattice);
    SolverScratch scratch;
    auto r = SolveOnGrid(*g, polar, wind, 0, {}, nullptr, &scratch);
    ASSERT_TRUE(r.ok() && r->reachable);
    const std::vector<Isochrone> lines = TraceIsochrones(*g, scratch.earliest, 0, 24);
    ASSERT_EQ(lines.size(), 4u) << LatticeName(lattice);  // 24, 48, 72, 96 h of 100 h
    for (const Isochrone& line : lines) {
      ASSERT_FALSE(line.points.empty());
      EXPECT_LE(line.points.size(), size_t(g->nodes_per_rank()));
      bool on_track = false;
      for (const LatLon& p : line.points) {
        const double from_s = HaversineNm(kEq0, p);
        EXPECT_LE(from_s, 6 * line.hours + 1e-6) << LatticeName(lattice) << " " << line.hours;
        if (std::fabs(p.lat_deg) < 1e-9) {
          on_track = true;
          EXPECT_NEAR(from_s, 6 * line.hours, 1e-6);
        }
      }
      EXPECT_TRUE(on_track);
    }
  }
}

TEST(WaveFactor, Table) {
  EXPECT_EQ(WaveSpeedFactor(0.0), 1.0);
  EXPECT_EQ(WaveSpeedFactor(0.2), 1.0);
  EXPECT_NEAR(WaveSpeedFactor(0.6), 0.99, 1e-12);
  EXPECT_NEAR(WaveSpeedFactor(1.05), 0.98, 1e-12);  // halfway from 0.6 to 1.5
  EXPECT_NEAR(WaveSpeedFactor(4.2), 0.83, 1e-12);
  EXPECT_NEAR(WaveSpeedFactor(8.2), 0.60, 1e-12);
  EXPECT_NEAR(WaveSpeedFactor(12.0), 0.60, 1e-12);
  EXPECT_EQ(WaveSpeedFactor(std::nan("")), 1.0);
}

}  // namespace
}  // namespace wxroute
