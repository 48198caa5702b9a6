// The arcs' weather (ArcWeather: start node or trapezoid) against Zermelo's problem solved
// exactly by shooting (tests/reference/zermelo.h), on tracks that are not mirror-symmetric, where
// the start node's first-order error does not cancel between the outward and return halves.
// Prints the error table of docs/method.md ("Arc costs: the weather along an arc").
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <map>
#include <vector>

#include "core/grid/route_grid.h"
#include "core/solver/earliest_arrival.h"
#include "tests/reference/zermelo.h"

namespace wxroute {
namespace {

struct Case {
  double shear;
  LatLon start, finish;
};

double RouterHours(const Case& c, double dn, ArcWeather scheme) {
  GridSpec spec;
  spec.start = c.start;
  spec.finish = c.finish;
  spec.dn_nm = dn;
  spec.half_width_nm = 80;
  auto grid = RouteGrid::Build(spec);
  EXPECT_TRUE(grid.ok()) << grid.status();
  const Polar boat = reference::ConstantSpeedPolar(6);
  const reference::ShearCurrentWeather current(c.shear);
  SolveOptions o;
  o.arc_weather = scheme;
  auto r = SolveOnGrid(**grid, boat, current, 0.0, o, nullptr);
  EXPECT_TRUE(r.ok()) << r.status();
  return r.ok() && r->reachable ? r->voyage_hours : std::nan("");
}

TEST(ArcWeather, ZermeloOffTheAxisTrapezoidConvergesFromAbove) {
  // 6 kn; an eastward current a * y; finishes north and south of the start's latitude.
  const std::vector<Case> cases = {{0.03, {0, -140}, {1, -135}},
                                   {-0.02, {-0.5, -140}, {0.5, -135}}};
  const std::vector<double> dns = {20, 10, 5, 2.5};
  for (const Case& c : cases) {
    auto exact = reference::SolveZermelo(reference::FlatProblemFromSphere(
        {c.start.lat_deg, c.start.lon_deg}, {c.finish.lat_deg, c.finish.lon_deg}, 6, c.shear));
    ASSERT_TRUE(exact.ok()) << exact.status();
    std::map<ArcWeather, std::vector<double>> errors;
    for (ArcWeather scheme : {ArcWeather::kStartNode, ArcWeather::kTrapezoid}) {
      for (double dn : dns) {
        const double hours = RouterHours(c, dn, scheme);
        ASSERT_TRUE(std::isfinite(hours));
        const double err = (hours - exact->time_h) / exact->time_h;
        errors[scheme].push_back(err);
        std::printf("[ zermelo a %+.2f to %+.1f ] %-9s d_n %5.2f: %.5f h (exact %.5f h) %+.4f %%\n",
                    c.shear, c.finish.lat_deg, ArcWeatherName(scheme), dn, hours, exact->time_h,
                    100 * err);
      }
    }
    for (ArcWeather scheme : {ArcWeather::kStartNode, ArcWeather::kTrapezoid}) {
      const auto& e = errors[scheme];
      for (size_t i = 1; i < e.size(); ++i) {
        std::printf("[ zermelo a %+.2f to %+.1f ] %-9s observed order %.4g -> %.4g nm: %.2f\n",
                    c.shear, c.finish.lat_deg, ArcWeatherName(scheme), dns[i - 1], dns[i],
                    std::log(std::fabs(e[i - 1] / e[i])) / std::log(2.0));
      }
    }
    // Measured (docs/method.md): a +0.03 to lat 1: start +1.43, +0.69, +0.34, +0.16 %,
    // trapezoid +0.65, +0.31, +0.14, +0.060 % (order 1.08, 1.17, 1.18: the lattice's positions
    // and headings dominate, and the trapezoid removes more than half the error); a -0.02 from
    // lat -0.5 to 0.5: start -0.055, -0.015, -0.028, -0.018 % (its bias, fast, cancels the
    // lattice's slow error by chance: not monotone), trapezoid +0.53, +0.28, +0.13, +0.059 %
    // (order 0.93, 1.15, 1.09, monotone from above, as a grid study needs).
    const auto& start = errors[ArcWeather::kStartNode];
    const auto& trap = errors[ArcWeather::kTrapezoid];
    for (size_t i = 0; i < dns.size(); ++i) {
      EXPECT_GT(trap[i], -5e-4) << "faster than the optimum beyond the flat mapping: " << dns[i];
      if (c.shear > 0) {
        EXPECT_LT(trap[i], 0.6 * start[i]) << dns[i];
      }
      if (i > 0) {
        const double order = std::log(trap[i - 1] / trap[i]) / std::log(2.0);
        EXPECT_GT(order, 0.8) << dns[i];
        EXPECT_LT(order, 1.6) << dns[i];
      }
    }
    EXPECT_LT(trap[2], 1.5e-3);  // d_n 5
    EXPECT_LT(trap[3], 7e-4);    // d_n 2.5
  }
}

}  // namespace
}  // namespace wxroute
