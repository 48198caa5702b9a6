// The benchmark case of the issue: Upolu -> Moorea (docs/paper-method.md §6) with the Boeck canoe
// polar on the seeded synthetic field.
#pragma once

#include <algorithm>
#include <chrono>
#include <cstdlib>
#include <memory>
#include <string>
#include <vector>

#include "core/polar/polar_io.h"
#include "core/router/router.h"
#include "core/weather/synthetic_weather.h"

namespace wxroute::bench {

using Clock = std::chrono::steady_clock;
inline double Ms(Clock::time_point a, Clock::time_point b) {
  return std::chrono::duration<double, std::milli>(b - a).count();
}
// The upper median (the middle element, or the later of the two middle ones).
inline double Median(std::vector<double> v) {
  std::sort(v.begin(), v.end());
  return v[v.size() / 2];
}

inline const LatLon kUpolu{-13.917, -171.750};
inline const LatLon kMoorea{-17.530, -149.830};
inline constexpr double kDeparture1985 = 131496.0;  // 1985-01-01T00:00Z in epoch hours

inline Polar LoadBoeck() {
  auto polar = ReadPolarFile(std::string(WXROUTE_DATA_DIR) + "/polars/boeck-v2.csv");
  if (!polar.ok()) {
    std::fprintf(stderr, "%s\n", std::string(polar.status().message()).c_str());
    std::exit(1);
  }
  return *polar;
}

// Synthetic weather over the region every grid of the Upolu -> Moorea case covers.
inline std::shared_ptr<const GriddedWeather> SyntheticFor(Router& router, double dn_nm,
                                                          bool currents, double days = 45) {
  RouteRequest r;
  r.start = kUpolu;
  r.finish = kMoorea;
  r.dn_nm = dn_nm;
  r.lattice = Lattice::kPaper;  // the paper's region, so both lattices sail the same field
  SyntheticWeatherSpec s;
  s.seed = 1985;
  s.region = PadBox(*router.Region(r), 2.0);
  s.begin_hours = kDeparture1985 - 6;
  s.end_hours = kDeparture1985 + days * 24;
  s.currents = currents;
  return *MakeSyntheticWeather(s);
}

}  // namespace wxroute::bench
