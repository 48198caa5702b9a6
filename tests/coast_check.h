// An on-land check of whole routes for tests, independent of the router's land code: the parity
// of level-1 GSHHG shoreline crossings (ParityIsLand, tests/land_parity.h) carried along a path
// sampled every few tenths of a nm, from Coastline's raw vertices and edges (no bins, corners,
// tiles, rasters or water graphs of core/land involved). Edges are straight in (lon, lat), as
// Coastline::IsLand treats them (coastline.h). Used by tests/harbour_pairs_test.cc.
#pragma once

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <unordered_map>
#include <vector>

#include "core/common/units.h"
#include "core/geodesy/great_circle.h"
#include "core/land/coastline.h"
#include "tests/land_parity.h"

namespace wxroute::testing_coast {

// Whether the straight (x, y) segments p0-p1 and q0-q1 cross properly (strict sign test).
inline bool StraightSegmentsCross(double px0, double py0, double px1, double py1, double qx0,
                                  double qy0, double qx1, double qy1) {
  auto side = [](double ax, double ay, double bx, double by, double cx, double cy) {
    return (bx - ax) * (cy - ay) - (by - ay) * (cx - ax);
  };
  const double d1 = side(px0, py0, px1, py1, qx0, qy0), d2 = side(px0, py0, px1, py1, qx1, qy1);
  const double d3 = side(qx0, qy0, qx1, qy1, px0, py0), d4 = side(qx0, qy0, qx1, qy1, px1, py1);
  return ((d1 > 0) != (d2 > 0)) && ((d3 > 0) != (d4 > 0));
}

// Points every at most step_nm along the great circles between consecutive path points (the
// path points themselves included).
inline std::vector<LatLon> SamplePath(const std::vector<LatLon>& path, double step_nm) {
  std::vector<LatLon> out;
  for (size_t i = 0; i < path.size(); ++i) {
    if (i == 0) {
      out.push_back(path[0]);
      continue;
    }
    const Vec3 a = VecFromLatLon(path[i - 1]), b = VecFromLatLon(path[i]);
    const double d = HaversineNm(path[i - 1], path[i]);
    const int n = std::max(1, static_cast<int>(std::ceil(d / step_nm)));
    const double omega = std::acos(std::clamp(a[0] * b[0] + a[1] * b[1] + a[2] * b[2], -1.0, 1.0));
    for (int k = 1; k <= n; ++k) {
      if (k == n || omega < 1e-12) {
        if (k == n) out.push_back(path[i]);
        continue;
      }
      const double t = double(k) / n;
      const double sa = std::sin((1 - t) * omega) / std::sin(omega);
      const double sb = std::sin(t * omega) / std::sin(omega);
      out.push_back(
          LatLonFromVec({sa * a[0] + sb * b[0], sa * a[1] + sb * b[1], sa * a[2] + sb * b[2]}));
    }
  }
  return out;
}

// Samples of a path that lie on land, found by carrying the parity along the path: the first
// sample's state by ParityIsLand from `sea` (a point known to be open sea), every later one by
// the crossings of the straight segment from the previous sample, looked up in a cell index of
// the level-1 edges built here.
class PathLandCheck {
 public:
  explicit PathLandCheck(const Coastline& c) : c_(c) {
    for (const CoastEdge& e : c.edges()) {
      if (e.level != 1) continue;
      const CoastVertex& a = c.vertices()[e.a];
      const CoastVertex& b = c.vertices()[e.b];
      const int cx0 = Cell(std::min(a.lon_deg, b.lon_deg)),
                cx1 = Cell(std::max(a.lon_deg, b.lon_deg));
      const int cy0 = Cell(std::min(a.lat_deg, b.lat_deg)),
                cy1 = Cell(std::max(a.lat_deg, b.lat_deg));
      for (int x = cx0; x <= cx1; ++x) {
        for (int y = cy0; y <= cy1; ++y) cells_[Key(x, y)].push_back(&e);
      }
    }
  }

  struct Result {
    std::vector<LatLon> on_land;  // the samples on land
    size_t samples = 0;
  };

  // Whether every point of `path` (sampled every step_nm) lies in the loaded bins is the
  // caller's to ensure (Coastline::CoversBox).
  Result Check(const LatLon& sea, const std::vector<LatLon>& path, double step_nm) const {
    Result r;
    const std::vector<LatLon> s = SamplePath(path, step_nm);
    r.samples = s.size();
    if (s.empty()) return r;
    bool land = ParityIsLand(c_, sea, s[0]);
    if (land) r.on_land.push_back(s[0]);
    for (size_t i = 1; i < s.size(); ++i) {
      if (Crossings(s[i - 1], s[i]) % 2 == 1) land = !land;
      if (land) r.on_land.push_back(s[i]);
    }
    return r;
  }

 private:
  static constexpr double kCellDeg = 0.05;
  static int Cell(double deg) { return static_cast<int>(std::floor(deg / kCellDeg)); }
  static int64_t Key(int x, int y) { return (int64_t(x) << 32) ^ uint32_t(y); }

  int Crossings(const LatLon& p, const LatLon& q) const {
    const double x0 = c_.FrameLon(p.lon_deg), y0 = p.lat_deg;
    const double x1 = x0 + Wrap180(c_.FrameLon(q.lon_deg) - x0), y1 = q.lat_deg;
    std::vector<const CoastEdge*> seen;
    int n = 0;
    for (int x = Cell(std::min(x0, x1)); x <= Cell(std::max(x0, x1)); ++x) {
      for (int y = Cell(std::min(y0, y1)); y <= Cell(std::max(y0, y1)); ++y) {
        auto it = cells_.find(Key(x, y));
        if (it == cells_.end()) continue;
        for (const CoastEdge* e : it->second) {
          if (std::find(seen.begin(), seen.end(), e) != seen.end()) continue;
          seen.push_back(e);
          const CoastVertex& a = c_.vertices()[e->a];
          const CoastVertex& b = c_.vertices()[e->b];
          if (StraightSegmentsCross(x0, y0, x1, y1, a.lon_deg, a.lat_deg, b.lon_deg, b.lat_deg)) {
            ++n;
          }
        }
      }
    }
    return n;
  }

  const Coastline& c_;
  std::unordered_map<int64_t, std::vector<const CoastEdge*>> cells_;
};

}  // namespace wxroute::testing_coast
