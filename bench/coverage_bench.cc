// Coverage of the error bar: over uniform-wind cases (every 15 degrees, the four shipped polars),
// Zermelo shears and the ERA-Interim reference departures, how often the independent reference
// answer lies inside the router's reported bar, the median half-width, and the errors of the
// fine grid. The references come from tests/reference (written separately from the router).
//
//   coverage_bench [DATA_DIR] [lattice: converging|paper]
//
// Prints one line per case and the summary the issue asks for; bench/RESULTS.md keeps it.
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <string>
#include <vector>

#include "core/common/units.h"
#include "core/polar/polar_catalog.h"
#include "core/router/router.h"
#include "core/weather/dataset.h"
#include "tests/reference/era_reference.h"
#include "tests/reference/uniform_exact.h"
#include "tests/reference/zermelo.h"

namespace wxroute {
namespace {

struct Case {
  std::string family, name;
  double reference = 0;
  // A band around the reference inside which the true optimum lies (the reference's own
  // uncertainty); the case is covered when |V1 - reference| <= U + band.
  double band = 0;
  double v1 = 0, u = 0;
  bool covered = false;
};

RouteRequest Request(LatLon s, LatLon f, double departure, Lattice lattice) {
  RouteRequest r;
  r.start = s;
  r.finish = f;
  r.departure_hours = departure;
  r.dn_nm = 10;
  r.land.reset();
  r.lattice = lattice;
  if (lattice == Lattice::kPaper) {
    r.solve.arc_model = ArcModel::kPaper;
    r.solve.arc_weather = ArcWeather::kStartNode;
    r.estimator = ErrorEstimator::kCelikGci;
  }
  return r;
}

void Run(Router& router, const RouteRequest& r, const Polar& polar, const WeatherSource& w,
         Case* c) {
  auto result = router.Solve(r, polar, w);
  if (!result.ok() || !result->route.reachable) {
    c->v1 = std::nan("");
    c->u = std::nan("");
    return;
  }
  c->v1 = result->route.voyage_hours;
  c->u = result->error_bar ? result->error_bar->half_width_hours : std::nan("");
  c->covered = std::isfinite(c->u) && std::fabs(c->v1 - c->reference) <= c->u + c->band;
}

double Median(std::vector<double> v) {
  if (v.empty()) return std::nan("");
  std::sort(v.begin(), v.end());
  return v[v.size() / 2];
}

}  // namespace
}  // namespace wxroute

int main(int argc, char** argv) {
  using namespace wxroute;
  const std::string data = argc > 1 ? argv[1] : WXROUTE_DATA_DIR;
  const Lattice lattice =
      argc > 2 && std::string(argv[2]) == "paper" ? Lattice::kPaper : Lattice::kConverging;
  Router router;
  std::vector<Case> cases;

  // Uniform wind, 12 kn from every 15 degrees, 600 nm east along the equator. The reference is
  // L / (best speed made good), exact for a track on the equator; off the equator a tacking boat
  // can be up to 0.06 % faster on the sphere (docs/reference-solvers.md), the band.
  const LatLon s{0, -140}, f{0, -130};
  const double distance = reference::EquatorDistanceNm(-140, -130);
  for (const char* id : {"boeck-v2", "tongiaki", "first40-orgi", "first40-farr"}) {
    auto polar = LoadPolar(id, data);
    if (!polar.ok()) {
      std::fprintf(stderr, "%s\n", std::string(polar.status().message()).c_str());
      return 1;
    }
    for (int from = 0; from < 360; from += 15) {
      const double ws = 12 / kKnotsPerMps, a = DegToRad(from);
      const reference::UniformWeather w{-ws * std::sin(a), -ws * std::cos(a), 0, 0};
      Case c{"uniform", std::string(id) + " from " + std::to_string(from)};
      c.reference = reference::UniformExactHours(*polar, 1.0, w, 90.0, distance);
      c.band = 6e-4 * c.reference;
      if (!std::isfinite(c.reference)) continue;
      const reference::UniformWeatherSource source(w);
      Run(router, Request(s, f, 0, lattice), *polar, source, &c);
      cases.push_back(c);
    }
  }

  // Zermelo: 6 kn through the water, current towards east a * y; the flat-earth mapping's error
  // (below 0.05 % here, docs/reference-solvers.md) is the band.
  const Polar boat = reference::ConstantSpeedPolar(6);
  for (double shear : {-0.03, -0.02, -0.01, 0.01, 0.02, 0.03}) {
    for (double lat1 : {-1.0, 0.0, 1.0}) {
      const LatLon zs{0, -140}, zf{lat1, -135};
      auto exact = reference::SolveZermelo(reference::FlatProblemFromSphere(
          {zs.lat_deg, zs.lon_deg}, {zf.lat_deg, zf.lon_deg}, 6, shear));
      if (!exact.ok()) continue;
      Case c{"zermelo", "a " + std::to_string(shear) + " to lat " + std::to_string(lat1)};
      c.reference = exact->time_h;
      c.band = 5e-4 * c.reference;
      const reference::ShearCurrentWeather current(shear);
      Run(router, Request(zs, zf, 0, lattice), boat, current, &c);
      cases.push_back(c);
    }
  }

  // ERA-Interim July 2000, Moorea -> Hiva Oa, no land: the isochrone reference with its own
  // uncertainty (the difference of its two finest settings, at least 0.1 %).
  auto dataset = LoadDataset("tahiti-2000-07", data);
  if (!dataset.ok()) {
    std::fprintf(stderr, "%s\n", std::string(dataset.status().message()).c_str());
    return 1;
  }
  for (const reference::EraReferenceValue& v : reference::kEraReferenceValues) {
    auto polar = LoadPolar(v.polar, data);
    if (!polar.ok()) return 1;
    Case c{"era", std::string(v.polar) + " day " + std::to_string(v.departure_day)};
    c.reference = v.Reference();
    c.band = v.Uncertainty();
    Run(router,
        Request({reference::kEraStart.lat_deg, reference::kEraStart.lon_deg},
                {reference::kEraFinish.lat_deg, reference::kEraFinish.lon_deg},
                reference::kEraFirstDepartureHours + 24.0 * v.departure_day, lattice),
        *polar, *(*dataset)->weather(), &c);
    cases.push_back(c);
  }

  std::printf("lattice %s, d_n 10 nm, default error bars\n", LatticeName(lattice));
  std::vector<double> err, half;
  int covered = 0, with_bar = 0;
  for (const Case& c : cases) {
    const double e = (c.v1 - c.reference) / c.reference;
    std::printf("%-8s %-28s ref %9.3f h  V1 %9.3f h  U %8.3f h  err %+7.3f %%  %s\n",
                c.family.c_str(), c.name.c_str(), c.reference, c.v1, c.u, 100 * e,
                c.covered ? "covered" : "NOT covered");
    if (std::isfinite(e)) err.push_back(std::fabs(e));
    if (std::isfinite(c.u)) {
      ++with_bar;
      half.push_back(c.u / c.v1);
    }
    covered += c.covered;
  }
  for (const char* family : {"uniform", "zermelo", "era"}) {
    std::vector<double> fe;
    int n = 0, cov = 0;
    for (const Case& c : cases) {
      if (c.family != family) continue;
      ++n;
      cov += c.covered;
      if (std::isfinite(c.v1)) fe.push_back(std::fabs(c.v1 - c.reference) / c.reference);
    }
    std::printf("%-8s cases %3d  covered %3d (%.1f %%)  median |err| %.3f %%  worst %.3f %%\n",
                family, n, cov, 100.0 * cov / std::max(1, n), 100 * Median(fe),
                fe.empty() ? std::nan("") : 100 * *std::max_element(fe.begin(), fe.end()));
  }
  std::printf(
      "all      cases %3zu  covered %3d (%.1f %%)  with a bar %d  median half-width %.3f %% of "
      "V1  median |err| %.3f %%\n",
      cases.size(), covered, 100.0 * covered / std::max<size_t>(1, cases.size()), with_bar,
      100 * Median(half), 100 * Median(err));
  return 0;
}
