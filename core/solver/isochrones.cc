#include "core/solver/isochrones.h"

#include <cmath>

namespace wxroute {
namespace {

// Linear interpolation in latitude and unwrapped longitude (neighbouring nodes are at most a
// few d_n apart, far below the scale where the great circle departs from it).
LatLon Between(const LatLon& a, const LatLon& b, double f) {
  double dlon = b.lon_deg - a.lon_deg;
  if (dlon > 180) dlon -= 360;
  if (dlon < -180) dlon += 360;
  return {a.lat_deg + f * (b.lat_deg - a.lat_deg), NormalizeLonDeg(a.lon_deg + f * dlon)};
}

}  // namespace

std::vector<Isochrone> TraceIsochrones(const RouteGrid& grid, const std::vector<double>& earliest,
                                       double departure_hours, double every_hours, int max_lines) {
  std::vector<Isochrone> lines;
  const int n = grid.ranks(), m = grid.nodes_per_rank();
  if (!(every_hours > 0) || earliest.size() != size_t(n) * size_t(m)) return lines;
  double latest = departure_hours;
  for (double t : earliest) {
    if (std::isfinite(t) && t > latest) latest = t;
  }
  for (int level = 1; level <= max_lines; ++level) {
    const double hours = level * every_hours;
    const double t = departure_hours + hours;
    if (t > latest) break;
    Isochrone line;
    line.hours = hours;
    for (int j = 0; j < m; ++j) {
      double prev_t = departure_hours;
      LatLon prev = grid.start();
      bool prev_ok = true;  // the start is reached at departure
      for (int k = 0; k < n; ++k) {
        const double tk = earliest[size_t(k) * m + j];
        if (!std::isfinite(tk)) {
          prev_ok = false;
          continue;
        }
        if (tk >= t) {
          if (prev_ok && tk > prev_t) {
            line.points.push_back(Between(prev, grid.node(k, j), (t - prev_t) / (tk - prev_t)));
          }
          break;
        }
        prev_t = tk;
        prev = grid.node(k, j);
        prev_ok = true;
      }
    }
    if (!line.points.empty()) lines.push_back(std::move(line));
  }
  return lines;
}

}  // namespace wxroute
