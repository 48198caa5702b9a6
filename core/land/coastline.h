// GSHHG shorelines from GMT's binned netCDF-4 files (binned_GSHHS_<r>.nc, GSHHG 2.3.7 as Debian's
// gmt-gshhg-low / -high / -full install them), loaded for a region and queried exactly.
//
// The file format (as GMT's gmt_shore.c reads it): the globe is cut into square bins of
// Bin_size_in_minutes (20 deg at c, 10 at l, 5 at i), numbered row by row from the north pole
// and, in each row, eastwards from 0 deg E. A bin stores the GSHHG level of its four corner nodes
// (Embedded_node_levels_in_a_bin, 3 bits each: south-west in bits 9-11, then south-east,
// north-east, north-west) and the pieces ("segments") of the polygons that cross it. A segment
// has a level (1 land, 2 lake, 3 island in a lake, 4 pond in such an island; 5-6 mark the
// Antarctic grounding line, which is skipped: the ice front is used, as GMT does by default), an
// entry and an exit side (0 south, 1 east, 2 north, 3 west, 4 = a closed polygon inside the
// bin) and points stored as unsigned 16-bit offsets from the bin's south-west corner in units
// of bin_size / 65535.
//
// Geometry conventions:
//  * A shoreline edge joins two consecutive points. IsLand treats it as straight in (lon, lat)
//    (as GMT does); SegmentCrossesLand intersects the route's great circle with the edge's own
//    great circle. The two differ by the edge's bulge, L^2 tan(lat) / (8 R): under 1e-3 nm for
//    the edges of the i resolution (a few km at most), which is far below the data's accuracy.
//  * The GSHHG level of a point is the level of the bin's south-west corner plus the
//    crossings, in order, of the shoreline pieces met on the path that runs north along the
//    bin's west side from that corner to the point's latitude and then east to the point.
//  * For routing, "land" is the inside of any level-1 polygon: lakes, islands in lakes and
//    ponds count as land too (a boat cannot reach a lake). Level() gives the GSHHG level itself.
//  * Longitudes may be given in any convention (-180..180, 0..360, unwrapped past +-180): the
//    loaded bins form one continuous longitude frame starting at frame_west_deg(), so regions
//    across the antimeridian (Fiji, Tonga) work.
//
// A Coastline is immutable after Load and safe to share between threads.
#pragma once

#include <cstdint>
#include <memory>
#include <string>
#include <vector>

#include "core/common/status.h"
#include "core/geodesy/great_circle.h"
#include "core/grid/route_grid.h"

namespace wxroute {

enum class CoastResolution { kCrude, kLow, kIntermediate, kHigh, kFull };

// Parses "c", "l", "i", "h", "f" or "crude", "low", "intermediate", "high", "full" (any case).
// InvalidArgument naming the allowed values otherwise.
StatusOr<CoastResolution> ParseCoastResolution(const std::string& text);
// The one-letter code ("i") and the name ("intermediate") of a resolution.
const char* CoastResolutionLetter(CoastResolution r);
const char* CoastResolutionName(CoastResolution r);
// The Debian package that installs the resolution's file: gmt-gshhg-low (c, l, i),
// gmt-gshhg-high (h), gmt-gshhg-full (f).
const char* CoastResolutionPackage(CoastResolution r);
// File name of a resolution: "binned_GSHHS_i.nc".
std::string GshhgFileName(CoastResolution r);

// Directories searched for the files, in order: $WXROUTE_GSHHG_DIR when set and not empty, then
// /usr/share/gmt-gshhg and /usr/share/gshhg-gmt-nc4.
std::vector<std::string> GshhgSearchDirs();
// Path of the resolution's file in the first of `dirs` that holds a regular file of that name
// (default: GshhgSearchDirs()). NotFound naming the file, the directories searched and the
// Debian package that provides it.
StatusOr<std::string> FindGshhgFile(CoastResolution r);
StatusOr<std::string> FindGshhgFile(CoastResolution r, const std::vector<std::string>& dirs);

// One shoreline vertex: longitude in the coastline's frame (frame_west_deg() <= lon <
// frame_west_deg() + 360), latitude, and unit vector (VecFromLatLon of the same point).
struct CoastVertex {
  double lon_deg = 0;
  double lat_deg = 0;
  Vec3 v{};
};

// One shoreline edge from vertex a to vertex b (indices into Coastline::vertices()) of a polygon
// of GSHHG level `level`. Edges of one segment are stored consecutively (edge e + 1 starts where
// edge e ends) except where a new segment begins.
struct CoastEdge {
  uint32_t a = 0;
  uint32_t b = 0;
  uint8_t level = 1;
};

// True when the minor great-circle arc p-q meets the minor great-circle arc c-d (touching
// counts). n must be Cross(p, q) (need not be normalised). Valid when the two arcs together span
// less than 180 degrees. Pure; the predicate every land test of this module uses.
bool GreatCircleArcsMeet(const Vec3& p, const Vec3& q, const Vec3& n, const Vec3& c, const Vec3& d);

class Coastline {
 public:
  // Loads the bins of the resolution's file (FindGshhgFile) that intersect `region` (degrees;
  // a box ValidateBoundingBox accepts: longitudes unwrapped as in RouteGrid's BoundingBox; a
  // region 360 degrees wide loads every column). Errors: NotFound (no file, see
  // FindGshhgFile), InvalidArgument (bad region; a file that is not GSHHG binned netCDF or is
  // inconsistent, naming the file and what is wrong). Takes NetcdfMutex() while reading.
  static StatusOr<std::shared_ptr<const Coastline>> Load(CoastResolution r,
                                                         const BoundingBox& region);
  // The same from an explicit file path.
  static StatusOr<std::shared_ptr<const Coastline>> LoadFile(const std::string& path,
                                                             CoastResolution r,
                                                             const BoundingBox& region);

  CoastResolution resolution() const { return resolution_; }
  const std::string& path() const { return path_; }
  double bin_size_deg() const { return bin_deg_; }
  // Western edge of the loaded frame (degrees, a multiple of the bin size) and the loaded extent
  // (whole bins; longitudes in the frame, lon_min_deg == frame_west_deg()).
  double frame_west_deg() const { return frame_west_; }
  BoundingBox covered() const;
  int bins_loaded() const { return static_cast<int>(bins_.size()); }

  // Longitude moved into the loaded frame: frame_west_deg() <= result < frame_west_deg() + 360.
  double FrameLon(double lon_deg) const;
  // Whether p lies in a loaded bin (outside them the coastline knows nothing).
  bool Covers(const LatLon& p) const;
  // Whether every point of `box` (unwrapped longitudes) lies in loaded bins.
  bool CoversBox(const BoundingBox& box) const;

  // Whether p is inside a level-1 polygon (land, lakes included; see above). Exact for the
  // straight-edge polygon; O(edges near p's latitude in p's bin). False outside the loaded bins.
  bool IsLand(const LatLon& p) const;
  // The GSHHG level at p: 0 sea, 1 land, 2 lake, 3 island in a lake, 4 pond. 0 outside the
  // loaded bins.
  int Level(const LatLon& p) const;
  // Whether the minor great-circle arc a -> b touches land: a on land, or the arc meets a
  // level-1 shoreline edge (exact intersection of the two great circles, so features of any
  // size are caught, a 1-nm atoll included). Arcs up to a few thousand nm; only loaded bins are
  // searched. Cost grows with the arc's length (the arc is followed tile by tile, 1/20 of a bin).
  bool SegmentCrossesLand(const LatLon& a, const LatLon& b) const;
  // Great-circle distance in nm from p to the nearest level-1 shoreline edge within
  // `search_nm`, or +infinity when there is none that close (or none loaded).
  double DistanceToCoastNm(const LatLon& p, double search_nm) const;
  // p itself when it is not land; otherwise the sea point nearest p: 0.01 nm off the nearest
  // shoreline point, straight on from p or, where that is still land (the tip of a narrow bay),
  // the sea point nearest p on a 0.01-nm circle around it. FailedPrecondition when that is more
  // than max_nm away (the message names the point, the distance needed and the limit) or no sea
  // is loaded nearby; InvalidArgument for a non-finite point or a negative limit.
  StatusOr<LatLon> NearestSea(const LatLon& p, double max_nm) const;

  // Low-level access for LandMask and GridLand: all loaded vertices and edges (every level; the
  // land tests use level 1 only).
  const std::vector<CoastVertex>& vertices() const { return vertices_; }
  const std::vector<CoastEdge>& edges() const { return edges_; }
  int64_t land_edge_count() const { return static_cast<int64_t>(land_edges_.size()); }

  // One loaded bin (for LandMask's rasteriser).
  struct Bin {
    int index = 0;                          // GSHHG bin number
    double lon_w = 0;                       // west edge in the frame, degrees
    double lat_s = 0;                       // south edge, degrees
    uint8_t corner[4] = {};                 // levels at the SW, SE, NE, NW corners
    uint32_t edge_begin = 0, edge_end = 0;  // range in edges()
    // Endpoints of segments on the west side: (latitude, level), sorted by latitude.
    std::vector<std::pair<double, uint8_t>> west;
    // Edge lists by latitude band (kBands bands of bin_size / kBands): CSR into band_edges.
    std::vector<uint32_t> band_start;
    std::vector<uint32_t> band_edges;
  };
  static constexpr int kBands = 64;
  // The loaded bin holding p (after FrameLon), or nullptr.
  const Bin* BinAt(double frame_lon, double lat) const;
  const std::vector<Bin>& bins() const { return bins_; }
  // The number of level-1 crossings west of frame_lon on the path of the class comment, plus
  // whether the SW corner is land: IsLand is the parity of the sum. For the rasteriser.
  bool LandParityAt(const Bin& bin, double frame_lon, double lat) const;

 private:
  Coastline() = default;
  void BuildIndexes();
  // Calls fn(edge index) for every level-1 edge in tiles overlapping the frame box (may repeat).
  template <typename Fn>
  void ForEachLandEdgeInBox(double lon0, double lon1, double lat0, double lat1, Fn&& fn) const;

  CoastResolution resolution_ = CoastResolution::kIntermediate;
  std::string path_;
  double bin_deg_ = 0;
  int bins_per_row_ = 0;  // GSHHG bins in 360 degrees
  int bin_rows_ = 0;      // GSHHG bins in 180 degrees
  double frame_west_ = 0;
  int frame_cols_ = 0;                 // loaded bin columns
  int row_north_ = 0, row_south_ = 0;  // loaded GSHHG bin rows (0 = northernmost), inclusive
  std::vector<int32_t> bin_slot_;      // (row - row_north) * frame_cols + col -> bins_ index or -1
  std::vector<Bin> bins_;
  std::vector<CoastVertex> vertices_;
  std::vector<CoastEdge> edges_;
  std::vector<uint32_t> land_edges_;  // indices of level-1 edges
  // Tile index of level-1 edges over the loaded frame: tiles of tile_deg_, CSR.
  double tile_deg_ = 0;
  int tile_cols_ = 0, tile_rows_ = 0;
  double tile_lat0_ = 0;
  std::vector<uint32_t> tile_start_;
  std::vector<uint32_t> tile_edges_;
};

}  // namespace wxroute
