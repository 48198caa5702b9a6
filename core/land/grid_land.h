// Land on a route lattice: which nodes are on land and which arcs cross it, computed once per
// (grid, land mask) and shared by every departure, performance factor and thread.
//
// Method. Every arc from rank k to rank k+1 lies in the "strip" between the two frame meridians
// (RouteGrid's route frame: frame longitude a along the track, cross-track c). In the
// coordinates (s, T) = ((a - a_k) / da, tan c) the great circle from node i (t_i = tan c_i) to
// node j is exactly T(s) = t_i w(s) + t_j v(s), w = sin(da (1 - s)) / sin(da),
// v = sin(da s) / sin(da). The level-1 shoreline edges of the mask's coastline are mapped to
// (s, T) once and grouped into chunks of up to 8 consecutive edges; for a chunk's bounding box
// and a source node i, the destinations whose arcs can meet the box form one interval of t_j
// (t_j = (T - t_i w) / v is monotone in T, its extremes over the box lie at the corners or at
// the one interior turning point, which is evaluated too). Only those candidate arcs are tested,
// each exactly against the chunk's edges with GreatCircleArcsMeet, the predicate of
// Coastline::SegmentCrossesLand. A strip without shoreline costs nothing per arc; a node whose
// clearance (LandMask::ClearanceNm) covers its longest arc costs one look-up.
//
// Conventions: an arc into a land node or out of one is flagged 1 too (it does cross land), but
// blocked_arc_count() counts only arcs between two sea nodes (S and F included) that cross land.
// A GridLand is immutable after Build and safe to share between threads.
#pragma once

#include <cstdint>
#include <memory>
#include <vector>

#include "core/common/status.h"
#include "core/grid/huge_pages.h"
#include "core/grid/route_grid.h"
#include "core/land/land_mask.h"

namespace wxroute {

class GridLand {
 public:
  // Computes the land flags of every node and arc of `grid` against `mask`, whose raster must
  // cover the grid's bounding box (FailedPrecondition otherwise). Internal if the grid's route
  // frame cannot be reproduced (a bug). Neither argument is retained.
  static StatusOr<std::shared_ptr<const GridLand>> Build(const RouteGrid& grid,
                                                         const LandMask& mask);

  int ranks() const { return n_; }
  int nodes_per_rank() const { return m_; }
  int cone_half_nodes() const { return w_; }

  // Whether node j of rank k (k in 0..n-1, j in 0..m-1) is on land (such nodes are dropped).
  bool NodeOnLand(int k, int j) const { return node_land_[size_t(k) * m_ + j] != 0; }
  bool start_on_land() const { return start_land_; }
  bool finish_on_land() const { return finish_land_; }

  // The flags of the arcs from node i of rank k to the nodes of rank k+1 (k in 0..n-2), laid
  // out as the grid's table row i: arc_width(i) flags, flag 0 for destination arc_lo(i) (in
  // the paper's lattice, flag j for destination j). 1 = the arc crosses land. nullptr when
  // every one of them is clear.
  const uint8_t* BlockedArcs(int k, int i) const {
    const uint32_t o = row_offset_[size_t(k) * m_ + i];
    return o < kAllBlocked ? pool_.data() + o : o == kAllBlocked ? all_blocked_.data() : nullptr;
  }
  // The m flags of the arcs from S to nodes 0..m-1 of rank 0, nullptr when all clear.
  const uint8_t* BlockedFromStart() const { return start_row_; }
  // Whether the arc from node i of the last rank to F crosses land.
  bool BlockedToFinish(int i) const { return finish_[i] != 0; }

  // Nodes of ranks 0..n-1 on land.
  int64_t land_node_count() const { return land_nodes_; }
  // Arcs between two sea nodes that cross land (all ranks, S and F included).
  int64_t blocked_arc_count() const { return blocked_arcs_; }
  // Arcs whose exact test ran (candidates from the strip filter); for reports.
  int64_t arcs_tested() const { return arcs_tested_; }
  // Wall time of Build in ms.
  double build_ms() const { return build_ms_; }
  size_t MemoryBytes() const;

 private:
  GridLand() = default;
  // Build's phases: what the strips share, and the flags of one strip's arcs (grid_land.cc).
  struct BuildState;
  Status FlagStrip(int r, BuildState& st);

  int n_ = 0, m_ = 0, w_ = 0;
  std::vector<uint8_t> node_land_;
  bool start_land_ = false, finish_land_ = false;
  std::vector<uint8_t> pool_;         // stored rows of m flags
  std::vector<uint8_t> all_blocked_;  // row_stride ones, shared by land source nodes
  // Per node (n x m): its row's offset in pool_, or kAllBlocked / kAllClear. 4 bytes a node
  // (a pointer per node, and an offset per node while building, cost a first request 16).
  static constexpr uint32_t kAllBlocked = UINT32_MAX - 1, kAllClear = UINT32_MAX;
  std::vector<uint32_t, HugePageAllocator<uint32_t>> row_offset_;
  const uint8_t* start_row_ = nullptr;
  std::vector<uint8_t> finish_;  // m
  int64_t land_nodes_ = 0, blocked_arcs_ = 0, arcs_tested_ = 0;
  double build_ms_ = 0;
};

}  // namespace wxroute
