// The great-circle lattices: the paper's and the converging one (docs/lattice.md).
//
// The route S -> F is rotated onto the "route frame", a spherical coordinate system whose equator
// is the great circle through S and F (frame longitude a grows from S towards F, frame latitude c
// is the cross-track angle). Rank k (1..n) is the frame meridian a_k = k * D / (n + 1): the great
// circle perpendicular to the track at its centre. Node j (0..m-1) of every rank sits at the
// cross-track offset (j - (m-1)/2) * delta on it, where delta (node_spacing_nm) is d_n in the
// paper's lattice and d_n / K(d_n), K = K0 sqrt(d_ref / d_n), in the converging one.
//
// Arcs join node i of rank k to the nodes j of rank k+1 with |j - i| <= w (cone_half_nodes): one
// contiguous range [arc_lo(i), arc_hi(i)]. The paper's lattice joins every pair (w = m - 1); the
// converging lattice keeps the arcs within kConeMaxDeg of the track (w = floor(tan(theta_max) *
// rank spacing / delta)). In both, S joins every node of rank 1 and every node of rank n joins
// F (a start or finish tucked behind a headland can leave or arrive at any angle).
//
// A rotation about the frame pole maps rank k onto rank k+1 node for node, so the distance and
// the frame bearing of the arc from node i of rank k to node j of rank k+1 do not depend on k:
// the grid stores them once, as tables of m rows of `row_stride()` entries (row i holds the
// destinations arc_lo(i)..arc_hi(i) in order) shared by every rank, departure and performance
// factor. The true bearing of an arc is its frame bearing plus the node's north offset (the true
// bearing of frame north at the arc's first node). S and F are the centre nodes of ranks 0 and
// n+1; their arcs have tables of their own (start_row(), finish_arc(i)), m entries each.
//
// A RouteGrid is immutable after Build and safe to share between threads.
#pragma once

#include <algorithm>
#include <cstdint>
#include <memory>
#include <optional>
#include <vector>

#include "core/common/status.h"
#include "core/geodesy/great_circle.h"
#include "core/grid/huge_pages.h"

namespace wxroute {

inline constexpr int64_t kDefaultMaxArcs = 250'000'000;

enum class Lattice {
  kPaper,       // the paper's (docs/lattice.md): nodes d_n apart, all pairs of next ranks
  kConverging,  // docs/lattice.md: nodes d_n / K(d_n) apart, arcs within a cone of the track
};

// "paper" or "converging".
const char* LatticeName(Lattice lattice);

// The converging lattice's constants (docs/lattice.md): K(d_n) = K0 sqrt(d_ref / d_n) nodes per
// d_n across the track, and arcs at most theta_max off the track.
inline constexpr double kConvergingK0 = 4.0;
inline constexpr double kConvergingRefDnNm = 10.0;
inline constexpr double kConeMaxDeg = 72.0;

struct GridSpec {
  LatLon start;
  LatLon finish;
  double dn_nm = 10.0;
  // When set, m = 2 * floor(half_width / delta) + 1; otherwise the paper's half-width
  // (n rounded up to odd, minus 1, over 2, times d_n: the square domain as wide as the route is
  // long).
  std::optional<double> half_width_nm;
  // A grid with more arcs than this fails before allocating.
  int64_t max_arcs = kDefaultMaxArcs;
  Lattice lattice = Lattice::kConverging;
  // The converging lattice's cone half-angle off the track, in [30, 85] degrees (for
  // measurements; requests keep the default).
  double cone_max_deg = kConeMaxDeg;
};

// What a spec gives, before anything is allocated.
struct GridDimensions {
  int ranks = 0;            // n
  int nodes_per_rank = 0;   // m
  int cone_half_nodes = 0;  // w: arcs from node i reach nodes i-w..i+w of the next rank
  double node_spacing_nm = 0;
};

// Latitude/longitude extent of a grid's nodes. Longitudes are unwrapped around the start so a
// box that crosses the antimeridian has lon_max_deg > 180 (or lon_min_deg < -180).
struct BoundingBox {
  double lat_min_deg = 0, lat_max_deg = 0, lon_min_deg = 0, lon_max_deg = 0;
};

// The one check of a box given to the core or taken from a request (the land mask's region, the
// coastline's region, the REST /v1/land bbox). `what` names the box in the message. Accepted:
// - every edge finite (NaN and infinities are refused);
// - latitudes: south (lat_min_deg) and north (lat_max_deg) in [-90, 90], south < north (a box
//   may touch a pole);
// - longitudes, unwrapped (no wrap at +-180): the west edge (lon_min_deg) in [-360, 360] and the
//   east edge (lon_max_deg) east of it by more than 0 and at most 360 degrees, west < east <=
//   west + 360. A box across the antimeridian runs past it: 170..190 or -190..-170 (a grid's box
//   is unwrapped around its start, which is in [-180, 360], by less than half a turn either way;
//   so is every box the router builds). 360 wide is the whole globe.
// Refused, with a message naming the edge and what is allowed: west > east (a box across the
// antimeridian given as 170..-170: give the east edge plus 360), a zero-height or zero-width box
// (south == north, west == east: no area), a west edge beyond one turn (400..410, -1000..-900)
// and boxes wider than 360 degrees.
Status ValidateBoundingBox(const BoundingBox& box, const char* what);

// What a spec would build, found without building it.
struct GridPlan {
  double route_nm = 0;
  int ranks = 0;
  int nodes_per_rank = 0;
  int cone_half_nodes = 0;  // w (m - 1 in the paper's lattice)
  double node_spacing_nm = 0;
  int64_t arcs = 0;
  int64_t table_entries = 0;
};

class RouteGrid {
 public:
  // The checks of Build without allocating: everything a request's numbers could get wrong
  // (and every count derived from them) is refused here, before any work.
  static StatusOr<GridPlan> Plan(const GridSpec& spec);
  // Validates the spec with Plan (finite coordinates in range, S != F, not antipodal, d_n > 0,
  // half-width > 0, a known lattice, the cone within 30..85 degrees, the lattice within 80
  // degrees of the track, and the budget: arcs and nodes at most max_arcs, table entries at most
  // min(max_arcs, 4097^2)) before allocating anything, then builds the lattice.
  static StatusOr<std::shared_ptr<const RouteGrid>> Build(const GridSpec& spec);
  // Build(spec)->bounding_box(), bit for bit, without building: only the nodes that can be
  // extreme in latitude or longitude are converted to latitude and longitude (a request's
  // land raster covers its grids before they are built; docs/lattice.md). Errors as Plan.
  static StatusOr<BoundingBox> BoundingBoxFor(const GridSpec& spec);

  // Ranks, nodes per rank, cone and node spacing a spec's lattice gives over a route of
  // route_nm, without building (for budgets and reports). Counts saturate at 1e9.
  static GridDimensions Dimensions(double route_nm, double dn_nm,
                                   std::optional<double> half_width_nm, Lattice lattice,
                                   double cone_max_deg = kConeMaxDeg);
  // Node spacing across the track: d_n (paper), d_n / K(d_n) (converging).
  static double NodeSpacingNm(Lattice lattice, double dn_nm);
  // Arcs of a lattice: m (S to rank 1) + (n-1) sum_i (hi_i - lo_i + 1) + m (rank n to F); the
  // paper's lattice (w >= m - 1) has m + (n-1) m^2 + m. Saturates at INT64_MAX.
  static int64_t ArcCount(int ranks, int nodes_per_rank, int cone_half_nodes);
  static int64_t ArcCount(int ranks, int nodes_per_rank) {
    return ArcCount(ranks, nodes_per_rank, nodes_per_rank);
  }
  // Entries of each rank-to-rank arc table, m x min(m, 2w + 1) (m x m in the paper's lattice),
  // saturated at INT64_MAX; bounded by the budget too, since a one-rank grid has few arcs but
  // may still have large tables.
  static int64_t TableEntries(int nodes_per_rank, int cone_half_nodes);
  static int64_t TableEntries(int nodes_per_rank) {
    return TableEntries(nodes_per_rank, nodes_per_rank);
  }

  const GridSpec& spec() const { return spec_; }
  int ranks() const { return n_; }
  int nodes_per_rank() const { return m_; }
  int centre() const { return (m_ - 1) / 2; }
  Lattice lattice() const { return spec_.lattice; }
  double dn_nm() const { return spec_.dn_nm; }
  double node_spacing_nm() const { return node_spacing_nm_; }
  double route_nm() const { return route_nm_; }
  double rank_spacing_nm() const { return rank_spacing_nm_; }
  int cone_half_nodes() const { return w_; }
  int64_t arc_count() const { return ArcCount(n_, m_, w_); }
  BoundingBox bounding_box() const { return bbox_; }

  // Node j of rank k, k in 0..n-1 (rank k+1 of docs/paper-method.md §1).
  LatLon node(int k, int j) const { return nodes_[Index(k, j)]; }
  double north_offset_deg(int k, int j) const { return north_offset_deg_[Index(k, j)]; }
  const LatLon& start() const { return spec_.start; }
  const LatLon& finish() const { return spec_.finish; }
  double start_north_offset_deg() const { return start_north_offset_deg_; }

  // The destinations of node i (of any rank) in the next rank: arc_lo(i)..arc_hi(i),
  // arc_width(i) of them.
  int arc_lo(int i) const { return std::max(0, i - w_); }
  int arc_hi(int i) const { return std::min(m_ - 1, i + w_); }
  int arc_width(int i) const { return arc_hi(i) - arc_lo(i) + 1; }
  bool HasArc(int i, int j) const { return j >= arc_lo(i) && j <= arc_hi(i); }
  // Entries per stored row: min(m, 2w + 1); m in the paper's lattice.
  int row_stride() const { return stride_; }

  // Arc tables: row i holds the arcs from source node i to destinations arc_lo(i)..arc_hi(i),
  // entry 0 being destination arc_lo(i) (in the paper's lattice, entry j is destination j).
  const double* arc_distance_nm(int i) const { return &distance_nm_[size_t(i) * stride_]; }
  const double* arc_frame_bearing_deg(int i) const {
    return &frame_bearing_deg_[size_t(i) * stride_];
  }
  const double* arc_frame_bearing_sin(int i) const {
    return &frame_bearing_sin_[size_t(i) * stride_];
  }
  const double* arc_frame_bearing_cos(int i) const {
    return &frame_bearing_cos_[size_t(i) * stride_];
  }
  // Entry of the arc i -> j in its row (HasArc(i, j) must hold).
  size_t ArcEntry(int i, int j) const { return size_t(i) * stride_ + size_t(j - arc_lo(i)); }
  struct Arc {
    double distance_nm, frame_bearing_deg, frame_bearing_sin, frame_bearing_cos;
  };
  Arc arc(int i, int j) const {
    const size_t e = ArcEntry(i, j);
    return {distance_nm_[e], frame_bearing_deg_[e], frame_bearing_sin_[e], frame_bearing_cos_[e]};
  }
  // One row of arcs as the kernel takes it: destinations lo..lo+len-1.
  struct ArcRow {
    int lo, len;
    const double *distance_nm, *frame_bearing_deg, *frame_bearing_sin, *frame_bearing_cos;
  };
  ArcRow row(int i) const {
    return {arc_lo(i),
            arc_width(i),
            arc_distance_nm(i),
            arc_frame_bearing_deg(i),
            arc_frame_bearing_sin(i),
            arc_frame_bearing_cos(i)};
  }
  // S -> every node of rank 1 (lo = 0, len = m), in S's frame (north offset
  // start_north_offset_deg()).
  ArcRow start_row() const {
    return {0, m_, start_[0].data(), start_[1].data(), start_[2].data(), start_[3].data()};
  }
  Arc start_arc(int j) const { return {start_[0][j], start_[1][j], start_[2][j], start_[3][j]}; }
  // Node i of rank n -> F.
  Arc finish_arc(int i) const {
    return {finish_[0][i], finish_[1][i], finish_[2][i], finish_[3][i]};
  }

  size_t MemoryBytes() const;

 private:
  RouteGrid() = default;
  size_t Index(int k, int j) const { return size_t(k) * m_ + j; }

  GridSpec spec_;
  int n_ = 0;
  int m_ = 0;
  int w_ = 0;
  int stride_ = 0;
  double node_spacing_nm_ = 0;
  double route_nm_ = 0;
  double rank_spacing_nm_ = 0;
  double start_north_offset_deg_ = 0;
  BoundingBox bbox_;
  // Large, and first touched by the first request: in huge pages (core/grid/huge_pages.h).
  template <typename T>
  using BigVector = std::vector<T, HugePageAllocator<T>>;
  BigVector<LatLon> nodes_;
  BigVector<double> north_offset_deg_;
  BigVector<double> distance_nm_;
  BigVector<double> frame_bearing_deg_;
  BigVector<double> frame_bearing_sin_;
  BigVector<double> frame_bearing_cos_;
  // Distance, frame bearing, its sine and cosine: S -> node j of rank 1, node i of rank n -> F.
  std::vector<double> start_[4], finish_[4];
};

// Validates a position: finite, latitude in [-90, 90], longitude in [-180, 360].
Status ValidatePosition(const LatLon& p, const char* what);

}  // namespace wxroute
