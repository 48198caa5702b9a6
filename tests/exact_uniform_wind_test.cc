// The router against exact answers in uniform wind (tests/exact_reference.h): along the equator
// the minimum time over L nm is L / r(TWA), r the radius of the polar's convex hull, for every
// wind direction in 15 degree steps, TWS 8, 12 and 16 kn, the shipped polars and L = 300 and
// 600 nm; and the case of a polar that cannot sail closer than 50 degrees.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <string>
#include <vector>

#include "core/polar/polar_io.h"
#include "core/router/router.h"
#include "core/weather/gridded_weather.h"
#include "tests/exact_reference.h"

namespace wxroute {
namespace {

const char* const kShipped[] = {"boeck-v2", "tongiaki", "first40-orgi", "first40-farr"};

double RouterHours(Router& router, const Polar& polar, double tws, double twd, LatLon a, LatLon b,
                   double dn, ArcModel model) {
  RouteRequest r;
  r.start = a;
  r.finish = b;
  r.dn_nm = dn;
  r.error_bars = false;
  r.land.reset();
  r.solve.arc_model = model;
  // The paper's single-heading arcs go with the paper's lattice (the paper's method).
  r.lattice = model == ArcModel::kPaper ? Lattice::kPaper : Lattice::kConverging;
  const UniformWeather wind(tws, twd, std::nullopt, 0, 0);
  auto result = router.Solve(r, polar, wind);
  EXPECT_TRUE(result.ok()) << result.status();
  return result.ok() && result->route.reachable ? result->route.voyage_hours : 1e9;
}

struct Errors {
  std::vector<double> e;  // relative errors where the router found a route
  int no_route = 0;
  double fastest = 0, slowest = 0;  // signed: below and above the plane's L / r
  double Median() {
    std::sort(e.begin(), e.end());
    return e.empty() ? 0 : e[e.size() / 2];
  }
  double Worst() const { return e.empty() ? 0 : *std::max_element(e.begin(), e.end()); }
};

// Relative errors of the router over the whole case set at one d_n.
Errors Sweep(double dn, ArcModel model, const std::vector<double>& lengths) {
  Router router;
  Errors out;
  for (const char* name : kShipped) {
    auto polar = ReadPolarFile(std::string(WXROUTE_DATA_DIR) + "/polars/" + name + ".csv");
    EXPECT_TRUE(polar.ok()) << polar.status();
    const exact::Table raw{polar->twa_deg(), polar->tws_kn(), polar->speed_kn()};
    for (double tws : {8.0, 12.0, 16.0}) {
      const exact::Hull hull = exact::HullAt(raw, tws);
      for (double length : lengths) {
        const LatLon a{0, -140}, b{0, -140 + length / 60};
        const double d = exact::EquatorNm(a.lon_deg, b.lon_deg);
        for (int k = 0; k < 24; ++k) {
          const double twd = 15.0 * k;
          const double twa = std::fabs(std::remainder(90.0 - twd, 360.0));  // course 090
          const double exact_h = d / hull.Radius(twa);
          const double got = RouterHours(router, *polar, tws, twd, a, b, dn, model);
          if (got >= 1e9) {
            ++out.no_route;
            EXPECT_EQ(model, ArcModel::kPaper) << name << " tws " << tws << " twd " << twd;
            continue;
          }
          out.e.push_back(std::fabs(got - exact_h) / exact_h);
          out.fastest = std::min(out.fastest, (got - exact_h) / exact_h);
          out.slowest = std::max(out.slowest, (got - exact_h) / exact_h);
          if (model == ArcModel::kHull && dn <= 10) {
            EXPECT_LE(std::fabs(got - exact_h) / exact_h, 1e-2)
                << name << " tws " << tws << " twd " << twd << " L " << length << " d_n " << dn;
          }
        }
      }
    }
  }
  return out;
}

TEST(ExactUniformWind, HullArcsAtDefaultSpacing) {
  Errors e = Sweep(10, ArcModel::kHull, {300, 600});
  const double median = e.Median(), worst = e.Worst();
  std::printf("hull  d_n 10: %zu cases, median %.4f %%, worst %.4f %% (signed %+.4f .. %+.4f %%)\n",
              e.e.size(), 100 * median, 100 * worst, 100 * e.fastest, 100 * e.slowest);
  EXPECT_LE(median, 0.005);
  EXPECT_LE(worst, 0.01);
}

TEST(ExactUniformWind, HullArcsAtFineSpacing) {
  Errors e = Sweep(2.5, ArcModel::kHull, {300});
  const double median = e.Median(), worst = e.Worst();
  std::printf(
      "hull  d_n 2.5: %zu cases, median %.4f %%, worst %.4f %% (signed %+.4f .. %+.4f %%)\n",
      e.e.size(), 100 * median, 100 * worst, 100 * e.fastest, 100 * e.slowest);
  EXPECT_LE(worst, 0.001);
}

TEST(ExactUniformWind, PaperArcsMissTheTackingCourses) {
  // The paper's single-heading arcs converge to the best route over the lattice's headings:
  // where the best course is a tack or a gybe they are slow at any d_n (recorded, not a goal).
  Errors e = Sweep(10, ArcModel::kPaper, {300, 600});
  std::printf("paper d_n 10: %zu cases with a route (%d without), median %.4f %%, worst %.4f %%\n",
              e.e.size(), e.no_route, 100 * e.Median(), 100 * e.Worst());
  EXPECT_GT(e.Worst(), 0.05);
}

TEST(ExactUniformWind, TackingAtFiftyDegreesOnTheNose) {
  // 6 kn at TWA >= 50 and nothing closer, 10 kn from the east, 0,-140 -> 0,-130 (600.4 nm):
  // the exact optimum tacks at 50 degrees, 155.68 h.
  const Polar polar = *Polar::Create("tack50", {50, 180}, {5, 30}, {6, 6, 6, 6});
  const double d = exact::EquatorNm(-140, -130);
  const double exact_h = d / (6 * std::cos(50 * exact::kDeg));
  EXPECT_NEAR(exact_h, 155.68, 0.005);
  // On the sphere a wind from one true bearing everywhere is not quite the plane's uniform wind:
  // on the nose a tacking boat moves across the track at no cost (r = h / cos(beta) within the
  // tacking angles, so the time is the eastward progress over h), and off the equator the
  // meridians converge, so a route that tacks off the equator to latitude phi saves up to
  // 1 - cos(phi). The exact optimum in this field lies between L cos(phi_max) / h (phi_max the
  // grid's widest latitude, 300 nm or 5 degrees here) and L / h; the router must be in that
  // interval (it finds 155.47 h, 0.13 % below L / h).
  Router router;
  const double lower = exact_h * std::cos(5.0 * exact::kDeg);
  for (double dn : {20.0, 10.0, 5.0}) {
    const double got =
        RouterHours(router, polar, 10, 90, {0, -140}, {0, -130}, dn, ArcModel::kHull);
    EXPECT_LE(got, exact_h * (1 + 1e-4)) << "d_n " << dn;
    EXPECT_GE(got, lower) << "d_n " << dn;
    std::printf("tack50 hull d_n %g: %.2f h (L / h = %.2f h)\n", dn, got, exact_h);
  }
  const double paper =
      RouterHours(router, polar, 10, 90, {0, -140}, {0, -130}, 10, ArcModel::kPaper);
  std::printf("tack50 paper d_n 10: %.2f h\n", paper);
  EXPECT_GT(paper, 1.4 * exact_h);  // 229.6 h: the lattice's 45 degree arcs only
}

}  // namespace
}  // namespace wxroute
