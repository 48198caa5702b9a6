#include "core/land/shoreline.h"

#include <cmath>

namespace wxroute {
namespace {

bool InBox(const BoundingBox& box, double frame_lon, double lat) {
  if (lat < box.lat_min_deg || lat > box.lat_max_deg) return false;
  // Compare in any 360-degree shift of the frame.
  for (double shift : {-360.0, 0.0, 360.0}) {
    const double lon = frame_lon + shift;
    if (lon >= box.lon_min_deg && lon <= box.lon_max_deg) return true;
  }
  return false;
}

// Output longitude: the frame longitude shifted into [-180, 180) at the piece's first point and
// kept continuous after it.
double OutLon(double frame_lon, double* shift) { return frame_lon + *shift; }

}  // namespace

std::vector<ShorelinePiece> ShorelinePieces(const Coastline& coast, const BoundingBox& box,
                                            int max_level, double min_step_deg) {
  std::vector<ShorelinePiece> pieces;
  const auto& v = coast.vertices();
  const auto& e = coast.edges();
  auto flush = [&](size_t begin, size_t end) {  // edges [begin, end) form one piece
    if (begin >= end || e[begin].level > max_level) return;
    bool inside = false;
    for (size_t i = begin; i < end && !inside; ++i) {
      inside = InBox(box, v[e[i].a].lon_deg, v[e[i].a].lat_deg) ||
               InBox(box, v[e[i].b].lon_deg, v[e[i].b].lat_deg);
    }
    if (!inside) return;
    ShorelinePiece piece;
    piece.level = e[begin].level;
    const CoastVertex& first = v[e[begin].a];
    const CoastVertex& last = v[e[end - 1].b];
    piece.closed = e[end - 1].b == e[begin].a || (std::fabs(first.lon_deg - last.lon_deg) < 1e-9 &&
                                                  std::fabs(first.lat_deg - last.lat_deg) < 1e-9);
    double shift = NormalizeLonDeg(v[e[begin].a].lon_deg) - v[e[begin].a].lon_deg;
    auto add = [&](uint32_t idx, bool force) {
      const LatLon p{v[idx].lat_deg, OutLon(v[idx].lon_deg, &shift)};
      if (!force && !piece.points.empty() && min_step_deg > 0) {
        const LatLon& q = piece.points.back();
        if (std::fabs(p.lat_deg - q.lat_deg) < min_step_deg &&
            std::fabs(p.lon_deg - q.lon_deg) < min_step_deg) {
          return;
        }
      }
      piece.points.push_back(p);
    };
    add(e[begin].a, true);
    for (size_t i = begin; i < end; ++i) add(e[i].b, i + 1 == end);
    if (piece.points.size() >= (piece.closed ? 4u : 2u)) pieces.push_back(std::move(piece));
  };
  size_t begin = 0;
  for (size_t i = 1; i <= e.size(); ++i) {
    if (i == e.size() || e[i].a != e[i - 1].b || e[i].level != e[i - 1].level) {
      // A closed ring ends where it started; a new segment starts at a new vertex.
      flush(begin, i);
      begin = i;
    } else if (e[i - 1].b == e[begin].a && i > begin) {
      flush(begin, i);
      begin = i;
    }
  }
  // Bins that are land throughout (no shoreline inside, land at the corners).
  const double size = coast.bin_size_deg();
  for (const Coastline::Bin& bin : coast.bins()) {
    if (bin.edge_begin != bin.edge_end || bin.corner[0] != 1) continue;
    if (!InBox(box, bin.lon_w + size / 2, bin.lat_s + size / 2)) continue;
    ShorelinePiece piece;
    piece.closed = true;
    double shift = NormalizeLonDeg(bin.lon_w) - bin.lon_w;
    const double w = bin.lon_w + shift, s = bin.lat_s;
    piece.points = {{s, w}, {s, w + size}, {s + size, w + size}, {s + size, w}, {s, w}};
    pieces.push_back(std::move(piece));
  }
  return pieces;
}

}  // namespace wxroute
