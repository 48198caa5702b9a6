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

#include <cstdint>
#include <memory>
#include <vector>

#include "core/common/status.h"
#include "core/geodesy/great_circle.h"
#include "core/grid/huge_pages.h"
#include "core/grid/route_grid.h"
#include "core/land/coastline.h"

namespace wxroute {

struct LandMaskOptions {
  // Cell size in nm; 0 = from the resolution: c 8, l 3, i 1, h 0.5, f 0.25 nm (enlarged when
  // the raster would exceed max_cells).
  double cell_nm = 0;
  // The raster covers the region plus this margin on every side (great-circle arcs between
  // points of the region bulge out of its latitude range; 60 nm covers arcs up to ~1500 nm).
  double pad_nm = 60;
  int64_t max_cells = 24'000'000;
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

  int rows() const { return rows_; }
  int cols() const { return cols_; }
  double cell_nm() const { return cell_nm_; }
  double dlat_deg() const { return dlat_; }
  double dlon_deg() const { return dlon_; }
  int64_t land_cells() const { return land_cells_; }    // centre on land, no shoreline
  int64_t coast_cells() const { return coast_cells_; }  // a level-1 shoreline passes through
  // Wall time of the raster and distance field (excluding the coastline's loading) in ms.
  double build_ms() const { return build_ms_; }
  size_t MemoryBytes() const;

 private:
  LandMask() = default;
  static Status Validate(const BoundingBox& region, const LandMaskOptions& options);
  static void Layout(const BoundingBox& region, const LandMaskOptions& options, CoastResolution r,
                     LandMask* mask);
  void Rasterise();
  void DistanceTransform();
  // Raster cell of p or -1 when outside. Sets *row, *col.
  bool Cell(const LatLon& p, int* row, int* col) const;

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
};

}  // namespace wxroute
