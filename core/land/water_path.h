// Shortest water paths on a land raster (docs/land.md, "Departure and arrival legs" and "Routes
// around land").
//
// A WaterSearch lays a local lattice of `step_nm` spacing (equal in nm north-south and east-west
// at the origin's latitude) around its origin, which is a node itself, and runs Dijkstra from
// the origin over its water nodes (LandMask::IsLand false) joined to their 8 neighbours by edges
// that stay off land (LandMask::ArcIsClear, exact near the coast), out to `radius_nm` along the
// path. Paths read back from it are smoothed by line of sight: from each turning point the path
// goes straight to the farthest later node that a land-free great-circle arc reaches.
#pragma once

#include <cstdint>
#include <optional>
#include <vector>

#include "core/common/status.h"
#include "core/geodesy/great_circle.h"
#include "core/land/land_mask.h"

namespace wxroute {

struct WaterSearchOptions {
  // > 0: nodes nearer the coast than this (ClearanceNm) are left out, except within
  // free_radius_nm of the origin or of `target` (paths kept off the land by a margin).
  double min_clearance_nm = 0;
  double free_radius_nm = 0;
  std::optional<LatLon> target;
  // > 0 ends the search early, once the paths settled are half again as long as the first one
  // out to this clearance (plus two steps): enough for PathOut at this clearance.
  double stop_clearance_nm = 0;
  // > 0: the origin is also joined to every water node within this distance (at most 20 steps)
  // that a land-free great-circle arc reaches, not only to its 8 neighbours: an origin in a
  // creek narrower than the step, or one running off the lattice's 8 directions, gets out.
  double origin_reach_nm = 0;
};

class WaterSearch {
 public:
  // InvalidArgument for a non-finite origin, a radius outside (0, 1000] nm, a step outside
  // [0.05, 50] nm, a margin outside [0, 100] nm or more than 4 million lattice nodes;
  // FailedPrecondition when the origin is on land or outside the raster.
  static StatusOr<WaterSearch> Run(const LandMask& mask, const LatLon& origin, double radius_nm,
                                   double step_nm, const WaterSearchOptions& options = {});

  // The path out of the origin to the node with ClearanceNm >= clearance_nm that minimises the
  // path's length plus the great-circle distance from the node on to `toward`, smoothed;
  // nullopt when no such node lies within the radius. Points from the origin outwards.
  std::optional<std::vector<LatLon>> PathOut(double clearance_nm, const LatLon& toward) const;
  // The path from the origin to `target` (joined by a land-free arc to a node within two steps
  // of it), smoothed; nullopt when none lies within the radius.
  std::optional<std::vector<LatLon>> PathTo(const LatLon& target) const;

  double step_nm() const { return step_nm_; }
  int64_t nodes_settled() const { return settled_; }

 private:
  WaterSearch() = default;
  LatLon Node(int r, int c) const;
  std::vector<LatLon> Smooth(int64_t end, const std::optional<LatLon>& last) const;

  const LandMask* mask_ = nullptr;
  LatLon origin_;
  double step_nm_ = 0, dlat_ = 0, dlon_ = 0;
  int half_ = 0, side_ = 0;   // side = 2 * half + 1 nodes per row and column
  std::vector<double> dist_;  // path length from the origin in nm (inf: not reached)
  std::vector<int32_t> pred_;
  std::vector<int32_t> order_;  // settled nodes in order of distance
  int64_t settled_ = 0;
};

// Smooths a polyline by line of sight on the mask: keeps the first and last points and, from
// each kept point, the farthest later point reached by a land-free arc.
std::vector<LatLon> SmoothByLineOfSight(const LandMask& mask, const std::vector<LatLon>& points);

}  // namespace wxroute
