// An independent land test for the land tests: the parity of level-1 shoreline crossings of the
// straight (lon, lat) line from a point known to be open sea, over every loaded GSHHG edge (no
// bins, corners, tiles or rasters involved).
#pragma once

#include <cmath>
#include <string>

#include "absl/strings/str_format.h"
#include "core/common/units.h"
#include "core/geodesy/great_circle.h"
#include "core/land/coastline.h"

namespace wxroute {

// Land by the parity of shoreline crossings of the line from `sea` (open sea) to p.
inline bool ParityIsLand(const Coastline& c, const LatLon& sea, const LatLon& p) {
  const double x0 = c.FrameLon(sea.lon_deg), y0 = sea.lat_deg;
  const double x1 = x0 + Wrap180(c.FrameLon(p.lon_deg) - x0), y1 = p.lat_deg;
  int crossings = 0;
  for (const CoastEdge& e : c.edges()) {
    if (e.level != 1) continue;
    const CoastVertex& a = c.vertices()[e.a];
    const CoastVertex& b = c.vertices()[e.b];
    const double ax = x0 + Wrap180(a.lon_deg - x0), bx = ax + (b.lon_deg - a.lon_deg);
    auto side = [](double px, double py, double qx, double qy, double rx, double ry) {
      return (qx - px) * (ry - py) - (qy - py) * (rx - px);
    };
    const double d1 = side(x0, y0, x1, y1, ax, a.lat_deg), d2 = side(x0, y0, x1, y1, bx, b.lat_deg);
    const double d3 = side(ax, a.lat_deg, bx, b.lat_deg, x0, y0);
    const double d4 = side(ax, a.lat_deg, bx, b.lat_deg, x1, y1);
    if (((d1 > 0) != (d2 > 0)) && ((d3 > 0) != (d4 > 0))) ++crossings;
  }
  return crossings % 2 == 1;
}

// The first point of the great-circle arc a -> b, sampled every step_nm (both ends included),
// that the parity test puts on land, as text; empty when every sample is at sea.
inline std::string FirstLandOnArc(const Coastline& c, const LatLon& sea, const LatLon& a,
                                  const LatLon& b, double step_nm) {
  const double d = HaversineNm(a, b);
  const int steps = std::max(1, static_cast<int>(std::ceil(d / step_nm)));
  const double bearing = InitialBearingDeg(a, b);
  for (int k = 0; k <= steps; ++k) {
    const LatLon p = k == steps ? b : DestinationPoint(a, bearing, d * k / steps);
    if (ParityIsLand(c, sea, p)) {
      return absl::StrFormat("(%.5f, %.5f), %.2f nm along (%.5f, %.5f) -> (%.5f, %.5f)", p.lat_deg,
                             p.lon_deg, d * k / steps, a.lat_deg, a.lon_deg, b.lat_deg, b.lon_deg);
    }
  }
  return "";
}

}  // namespace wxroute
