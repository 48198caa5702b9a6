// A land/sea raster with a distance-to-land field over one region, for constant-time land tests
// in the solver's hot paths, backed by the exact Coastline where the raster cannot decide.
//
// Cells are regular in latitude and longitude: dlat = cell_nm / 60 degrees and dlon such that no
// cell is wider than cell_nm (at the latitude of the raster nearest the equator). Each cell
// records whether its centre is land (Coastline::IsLand) and whether a level-1 shoreline edge
// passes through it ("coast" cell); a cell with no shoreline is entirely land or entirely sea,
// so IsLand is exact everywhere (coast cells ask the Coastline).
//
// Clearance: a two-pass 3x3 chamfer distance transform from every land or coast cell (and from
// the raster's border, beyond which land is unknown), with the east-west spacing of the
// raster's most poleward latitude (plus 1 degree for great-circle bulge) so that the planar
// distance never exceeds the great-circle one. ClearanceNm = chamfer / kappa - cell diagonal,
// where kappa (about 1.08) is the chamfer metric's largest overestimate of the planar distance:
// a lower bound on the great-circle distance from any point of the cell to any land, capped at
// 500 nm.
//
// A LandMask is immutable after Build and safe to share between threads.
#pragma once

#include <algorithm>
#include <atomic>
#include <cmath>
#include <cstdint>
#include <functional>
#include <memory>
#include <mutex>
#include <string_view>
#include <vector>

#include "core/common/status.h"
#include "core/common/units.h"
#include "core/geodesy/great_circle.h"
#include "core/grid/huge_pages.h"
#include "core/grid/route_grid.h"
#include "core/land/coastline.h"

namespace wxroute {

// Why a route's end was moved (SnapToConnectedSea).
enum class SnapReason {
  kNone,           // not moved: at sea, in water connected to the open sea or the other end
  kOnLand,         // on land (lakes included)
  kEnclosedWater,  // at sea, but in water closed off from the open sea at this resolution
};
// "at sea", "on land", "in enclosed water".
const char* SnapReasonText(SnapReason reason);
// "none", "on_land", "enclosed_water" (the API's names), and back (kOnLand for any other text).
const char* SnapReasonName(SnapReason reason);
SnapReason SnapReasonFromName(std::string_view name);

// The answer of SnapToConnectedSea: where the point went and why (to == from, reason kNone and
// distance 0 when it stayed).
struct SeaSnap {
  LatLon from;
  LatLon to;
  double distance_nm = 0;
  SnapReason reason = SnapReason::kNone;
};

struct LandMaskOptions {
  // Cell size in nm; 0 = from the resolution: c 8, l 3, i 1, h 0.5, f 0.25 nm (enlarged when
  // the raster would exceed max_cells).
  double cell_nm = 0;
  // The raster covers the region plus this margin on every side (great-circle arcs between
  // points of the region bulge out of its latitude range; 60 nm covers arcs up to ~1500 nm).
  double pad_nm = 60;
  int64_t max_cells = 24'000'000;
  // 1 to 64. With 2 or more the build uses one helper thread (docs/lattice.md, "The first
  // request"): it first touches the raster's memory while the coastline loads (a fresh page
  // costs 10-40 us on a VM), then runs `alongside`, then computes the distance field while this
  // thread builds the water graph if `water_points` need it. Every value is the one-thread
  // build's: the pieces are the same code on disjoint data.
  int threads = 1;
  // The points that will be snapped (a route's ends and via points). With threads >= 2 the water
  // graph (WaterComponent, SnapToConnectedSea) is built during Build when one of them lies in
  // the raster but not in an open-sea cell, which is when SnapToConnectedSea would build it.
  std::vector<LatLon> water_points;
  // With threads >= 2, run on the helper thread once the raster's memory is touched: the
  // caller's own work that can overlap the coastline's loading (the router's polar hull). Not
  // run with one thread, when no thread can be had, or when the region or options are refused.
  std::function<void()> alongside;
};

class LandMask {
 public:
  // Loads the coastline of resolution r for the padded region and builds the mask. Errors as
  // Coastline::Load; InvalidArgument for a bad region or options.
  static StatusOr<std::shared_ptr<const LandMask>> Build(CoastResolution r,
                                                         const BoundingBox& region,
                                                         const LandMaskOptions& options = {});
  // Builds the mask from a loaded coastline, which must cover the padded region
  // (FailedPrecondition otherwise).
  static StatusOr<std::shared_ptr<const LandMask>> Build(std::shared_ptr<const Coastline> coast,
                                                         const BoundingBox& region,
                                                         const LandMaskOptions& options = {});

  const Coastline& coastline() const { return *coast_; }
  const std::shared_ptr<const Coastline>& shared_coastline() const { return coast_; }
  // The raster's extent (the padded region; longitudes unwrapped like the region's).
  BoundingBox extent() const {
    return {lat0_, lat0_ + rows_ * dlat_, lon0_, lon0_ + cols_ * dlon_};
  }
  // Whether p (any longitude convention) / every point of box lies inside the raster.
  bool Contains(const LatLon& p) const;
  bool ContainsBox(const BoundingBox& box) const;

  // Exact land test (Coastline::IsLand): O(1) from the raster except in coast cells and
  // outside the raster, where the Coastline is asked.
  bool IsLand(const LatLon& p) const;
  // A lower bound in nm on the great-circle distance from p to the nearest land (0 on land, in
  // coast cells, near the raster's border and outside it). O(1).
  double ClearanceNm(const LatLon& p) const;
  // Whether the great-circle arc a -> b stays off land. length_nm must be >= the arc's length
  // (the grid's arc table value). True in constant time when ClearanceNm(a) >= length_nm (the
  // arc lies in a land-free disk around a). Otherwise the arc is followed by sphere tracing:
  // from each point the arc advances by that point's clearance, and where the clearance drops
  // below two cells the next stretch (10 cells) is tested exactly with
  // Coastline::SegmentCrossesLand; so the answer equals !SegmentCrossesLand(a, b) (the raster
  // only skips stretches proven clear). Arcs outside the raster get the exact test throughout.
  bool ArcIsClear(const LatLon& a, const LatLon& b, double length_nm) const;
  // p itself when it is sea, else Coastline::NearestSea(p, max_nm) (FailedPrecondition beyond
  // max_nm, naming the point, the distance needed and the limit).
  StatusOr<LatLon> NearestSea(const LatLon& p, double max_nm) const;

  // Water connectivity (docs/land.md, "Connected water"). The raster's sea cells (no shoreline)
  // are joined side by side; each coast cell is cut into k x k sub-cells (k = cell / (base cell
  // / 4), so about 0.25 nm at i), a sub-cell is water when its centre is, and two neighbouring
  // water sub-cells are joined when the straight line between their centres stays off land
  // (exact Coastline test wherever a shoreline passes through either of them). Water that
  // reaches the raster's edge is "open" (the open sea beyond the region). Built on first use
  // (thread-safe), then O(1) per look-up.
  //
  // The component of sea point p: >= 0, or -1 when p is land or in a pocket of water smaller
  // than a sub-cell that the graph cannot place.
  int32_t WaterComponent(const LatLon& p) const;
  // Whether p lies in a cell without shoreline whose sea cells reach the raster's edge side by
  // side: connected to the open sea for certain. Needs only the graph's first stage (a pass
  // over the raster's rows, a few ms), not the coast cells' sub-cells.
  bool InOpenSeaCell(const LatLon& p) const;
  // Whether a component reaches the raster's edge (false for -1).
  bool ComponentIsOpen(int32_t component) const;
  // p itself (reason kNone) when it is sea in an open component or in `also_connected` (the
  // other end's component; -1 for none); otherwise the nearest point within max_nm of water in
  // such a component (reason kOnLand or kEnclosedWater), at least 0.01 nm off the shoreline and
  // joined to the water graph by a straight line clear of land. FailedPrecondition when there
  // is none that close (the message names the point, why it must move and the limit);
  // InvalidArgument for a non-finite point or limit, a limit outside 0..500 nm, or a point
  // outside the raster.
  StatusOr<SeaSnap> SnapToConnectedSea(const LatLon& p, double max_nm,
                                       int32_t also_connected = -1) const;
  // Sub-cells per coast-cell side (k above; builds the graph) and the graph's build time so far
  // in ms (0 until built; the first stage alone until a look-up needs the second).
  int water_subcells() const;
  double water_build_ms() const;

  int rows() const { return rows_; }
  int cols() const { return cols_; }
  double cell_nm() const { return cell_nm_; }
  double dlat_deg() const { return dlat_; }
  double dlon_deg() const { return dlon_; }
  int64_t land_cells() const { return land_cells_; }    // centre on land, no shoreline
  int64_t coast_cells() const { return coast_cells_; }  // a level-1 shoreline passes through
  // Wall time of the raster and distance field (excluding the coastline's loading; with threads
  // >= 2 including the water graph when it was built alongside) in ms.
  double build_ms() const { return build_ms_; }
  size_t MemoryBytes() const;

 private:
  LandMask() = default;
  static Status Validate(const BoundingBox& region, const LandMaskOptions& options);
  static void Layout(const BoundingBox& region, const LandMaskOptions& options, CoastResolution r,
                     LandMask* mask);
  // Layout, coastline (from `load`, given the raster's extent), raster, distance field.
  static StatusOr<std::shared_ptr<const LandMask>> BuildWith(
      CoastResolution r, const BoundingBox& region, const LandMaskOptions& options,
      const std::function<StatusOr<std::shared_ptr<const Coastline>>(const BoundingBox&)>& load);
  void AllocateRaster();  // dist_ all kFar (the border ring too), coast_bits_ all 0
  void Rasterise();
  void DistanceTransform();
  // Calls fn(row, col) for every cell of the raster cut `split` times finer (rows_ * split by
  // cols_ * split) that the edge p -> q (straight in lon/lat) passes through, by the cell boxes
  // of pieces no longer than half a cell (may repeat a cell).
  template <typename Fn>
  void ForEachEdgeCell(const CoastVertex& p, const CoastVertex& q, int split, Fn&& fn) const;
  // Raster cell of p or -1 when outside. Sets *row, *col.
  bool Cell(const LatLon& p, int* row, int* col) const;
  // The water graph, built once by EnsureWater.
  struct Water;
  const Water& EnsureRuns() const;   // the first stage: sea cells
  const Water& EnsureWater() const;  // both stages
  void BuildRuns(Water* w) const;
  void BuildWater(Water* w) const;
  size_t WaterMemoryBytes() const;  // 0 until the water graph is built

  std::shared_ptr<const Coastline> coast_;
  double lat0_ = 0, lon0_ = 0, dlat_ = 0, dlon_ = 0, cell_nm_ = 0;
  int rows_ = 0, cols_ = 0;
  double inv_dlat_ = 0, inv_dlon_ = 0;
  // Per cell, (rows + 2) x (cols + 2) with a border ring of 0: 0 on land (or shoreline, or
  // beyond the raster), else the chamfer distance to land in units of unit_nm_ (>= 1).
  std::vector<uint16_t, HugePageAllocator<uint16_t>> dist_;  // core/grid/huge_pages.h
  // One bit per cell (rows x cols): a level-1 shoreline passes through the cell.
  std::vector<uint64_t> coast_bits_;
  double unit_nm_ = 0;
  double scale_ = 0;         // unit_nm / kappa
  double diag_nm_ = 0;       // subtracted from every clearance
  double max_bulge_nm_ = 0;  // largest great-circle bulge of a level-1 edge
  int64_t land_cells_ = 0, coast_cells_ = 0;
  double build_ms_ = 0;
  mutable std::once_flag water_once_, fine_once_;
  mutable std::shared_ptr<Water> water_;
  // For the read-only getters: the first stage / both stages are built.
  mutable std::atomic<bool> water_runs_built_{false}, water_built_{false};
};

template <typename Fn>
void LandMask::ForEachEdgeCell(const CoastVertex& p, const CoastVertex& q, int split,
                               Fn&& fn) const {
  const double dlat = dlat_ / split, dlon = dlon_ / split;
  const int rows = rows_ * split, cols = cols_ * split;
  const double lon1 = lon0_ + cols_ * dlon_;
  const double xa = lon0_ + Wrap360(p.lon_deg - lon0_);
  const double xb = xa + (q.lon_deg - p.lon_deg);
  const int pieces =
      1 + static_cast<int>(
              std::max(std::fabs(xb - xa) / dlon, std::fabs(q.lat_deg - p.lat_deg) / dlat) * 2.0);
  for (double shift : {0.0, -360.0}) {
    const double sa = xa + shift, sb = xb + shift;
    if (std::max(sa, sb) < lon0_ || std::min(sa, sb) > lon1) continue;
    for (int k = 0; k < pieces; ++k) {
      const double t0 = double(k) / pieces, t1 = double(k + 1) / pieces;
      const double x0 = sa + (sb - sa) * t0, x1 = sa + (sb - sa) * t1;
      const double y0 = p.lat_deg + (q.lat_deg - p.lat_deg) * t0;
      const double y1 = p.lat_deg + (q.lat_deg - p.lat_deg) * t1;
      const double eps = 1e-9;
      const int c0 =
          std::max(0, static_cast<int>(std::floor((std::min(x0, x1) - eps - lon0_) / dlon)));
      const int c1 =
          std::min(cols - 1, static_cast<int>(std::floor((std::max(x0, x1) + eps - lon0_) / dlon)));
      const int r0 =
          std::max(0, static_cast<int>(std::floor((std::min(y0, y1) - eps - lat0_) / dlat)));
      const int r1 =
          std::min(rows - 1, static_cast<int>(std::floor((std::max(y0, y1) + eps - lat0_) / dlat)));
      for (int r = r0; r <= r1; ++r) {
        for (int c = c0; c <= c1; ++c) fn(r, c);
      }
    }
  }
}

}  // namespace wxroute
