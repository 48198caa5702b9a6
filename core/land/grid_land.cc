#include "core/land/grid_land.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <limits>
#include <utility>

#include "core/common/units.h"

namespace wxroute {
namespace {

constexpr int kChunkEdges = 8;
constexpr double kInf = std::numeric_limits<double>::infinity();
constexpr double kEpsA = 1e-9;  // slack on frame longitudes, radians

Vec3 Cross(const Vec3& a, const Vec3& b) {
  return {a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0]};
}
double Dot(const Vec3& a, const Vec3& b) { return a[0] * b[0] + a[1] * b[1] + a[2] * b[2]; }
Vec3 Normalized(const Vec3& a) {
  const double n = std::sqrt(Dot(a, a));
  return {a[0] / n, a[1] / n, a[2] / n};
}

// A run of consecutive level-1 shoreline edges, boxed in frame coordinates (a, T = tan c).
struct Chunk {
  double a_lo, a_hi, t_lo, t_hi;
  uint32_t first, count;  // range in the chunk edge array
};

struct FramePoint {
  double a, t;
};

// The route frame, as RouteGrid::Build makes it: e1 towards the start, pole normal to the
// start-finish great circle. At(v) gives (a, T): frame longitude and tan of the cross-track angle.
struct RouteFrame {
  Vec3 e1, e2, pole;
  FramePoint At(const Vec3& v) const {
    const double x = Dot(v, e1), y = Dot(v, e2), z = Dot(v, pole);
    return {std::atan2(y, x), z / std::hypot(x, y)};
  }
};

// The route frame, checked against the grid's corner and centre nodes (rank k at a = (k + 1) da,
// node j at c = (j - centre) dc); Internal when they disagree (a bug).
StatusOr<RouteFrame> ReproduceRouteFrame(const RouteGrid& grid, double da, double dc) {
  RouteFrame f;
  f.e1 = VecFromLatLon(grid.start());
  f.pole = Normalized(Cross(f.e1, VecFromLatLon(grid.finish())));
  f.e2 = Cross(f.pole, f.e1);
  const int n = grid.ranks(), m = grid.nodes_per_rank(), centre = grid.centre();
  for (int k : {0, n - 1}) {
    for (int j : {0, centre, m - 1}) {
      const FramePoint p = f.At(VecFromLatLon(grid.node(k, j)));
      if (std::fabs(p.a - (k + 1) * da) > 1e-9 ||
          std::fabs(std::atan(p.t) - (j - centre) * dc) > 1e-9) {
        return absl::InternalError(absl::StrFormat(
            "land: node (%d, %d) is at frame (%.12f, %.12f), expected (%.12f, %.12f)", k, j, p.a,
            std::atan(p.t), (k + 1) * da, (j - centre) * dc));
      }
    }
  }
  return f;
}

// The nodes' unit vectors, needed only by the exact arc tests (a few per cent of the nodes), so
// computed when first asked for. The storage is left uninitialised (most of it is never
// written, and zeroing it cost page faults).
class LazyNodeVectors {
 public:
  explicit LazyNodeVectors(const RouteGrid& grid)
      : grid_(grid),
        m_(grid.nodes_per_rank()),
        vec_(new Vec3[size_t(grid.ranks()) * size_t(m_)]),
        done_(size_t(grid.ranks()) * size_t(m_), 0) {}
  const Vec3& At(int k, int j) {
    const size_t q = size_t(k) * m_ + j;
    if (!done_[q]) {
      vec_[q] = VecFromLatLon(grid_.node(k, j));
      done_[q] = 1;
    }
    return vec_[q];
  }

 private:
  const RouteGrid& grid_;
  int m_;
  std::unique_ptr<Vec3[]> vec_;
  std::vector<uint8_t> done_;
};

// The level-1 shoreline near the route, in chunks of up to kChunkEdges consecutive edges boxed
// in frame coordinates, and the chunks of each strip: strip r (between frame meridians r da and
// (r + 1) da: rank r - 1, S for r = 0, to rank r, F for r = n) holds chunks
// strip_chunks[strip_start[r] .. strip_start[r + 1]).
struct Shoreline {
  std::vector<Chunk> chunks;
  std::vector<std::pair<Vec3, Vec3>> edges;  // the chunks' edges, as unit vectors
  std::vector<uint32_t> strip_start, strip_chunks;
};

// Boxes `mask`'s level-1 shoreline edges that can meet the grid (those near its lat/lon box,
// within the route's frame longitudes and not both beyond the cone's cross-track limit t_lim)
// into chunks of consecutive edges.
void ChunkShoreline(const Coastline& coast, const RouteFrame& frame, const BoundingBox& box,
                    double route_angle, double t_lim, Shoreline* out) {
  const auto& vx = coast.vertices();
  std::vector<FramePoint> fp(vx.size(), FramePoint{kInf, 0});
  std::vector<uint8_t> fp_done(vx.size(), 0);
  auto frame_of = [&](uint32_t vi) -> const FramePoint& {
    if (!fp_done[vi]) {
      fp[vi] = frame.At(vx[vi].v);
      fp_done[vi] = 1;
    }
    return fp[vi];
  };
  // Cheap pre-filter on the grid's own lat/lon box (plus 1 degree) before any trigonometry.
  const double lat_lo = box.lat_min_deg - 1, lat_hi = box.lat_max_deg + 1;
  const double lon_lo =
      box.lon_min_deg -
      1 / std::max(
              0.02,
              std::cos(DegToRad(std::min(89.0, std::max(std::fabs(lat_lo), std::fabs(lat_hi))))));
  const double lon_span = box.lon_max_deg - box.lon_min_deg + 2 * (box.lon_min_deg - lon_lo);
  auto near_grid = [&](const CoastVertex& v) {
    return v.lat_deg >= lat_lo && v.lat_deg <= lat_hi && Wrap360(v.lon_deg - lon_lo) <= lon_span;
  };
  const double margin_rad = 0.001 / kEarthRadiusNm;  // 0.001 nm of slack on every box
  Chunk cur{};
  bool open = false;
  uint32_t last_b = std::numeric_limits<uint32_t>::max();
  auto close = [&]() {
    if (open) out->chunks.push_back(cur);
    open = false;
  };
  for (const CoastEdge& e : coast.edges()) {
    if (e.level != 1) continue;
    const bool long_edge = std::fabs(vx[e.a].lat_deg - vx[e.b].lat_deg) +
                               std::fabs(vx[e.a].lon_deg - vx[e.b].lon_deg) >
                           0.5;
    if (!long_edge && !near_grid(vx[e.a]) && !near_grid(vx[e.b])) {
      close();
      continue;
    }
    const FramePoint& p = frame_of(e.a);
    const FramePoint& q = frame_of(e.b);
    const double alo = std::min(p.a, q.a), ahi = std::max(p.a, q.a);
    if (ahi - alo > kPi || ahi < -kEpsA || alo > route_angle + kEpsA ||
        (std::fabs(p.t) > t_lim && std::fabs(q.t) > t_lim && p.t * q.t > 0)) {
      close();
      continue;
    }
    const double tlo = std::min(p.t, q.t), thi = std::max(p.t, q.t);
    // The edge's own great circle overshoots its endpoints' T by at most |T| (ahi - alo)^2 / 8.
    const double big = std::max(std::fabs(tlo), std::fabs(thi));
    const double tm = margin_rad * (1 + big * big) + big * (ahi - alo) * (ahi - alo) / 8 + 1e-12;
    if (open && (e.a != last_b || cur.count >= kChunkEdges)) close();
    if (!open) {
      cur = {alo, ahi, tlo - tm, thi + tm, static_cast<uint32_t>(out->edges.size()), 0};
      open = true;
    } else {
      cur.a_lo = std::min(cur.a_lo, alo);
      cur.a_hi = std::max(cur.a_hi, ahi);
      cur.t_lo = std::min(cur.t_lo, tlo - tm);
      cur.t_hi = std::max(cur.t_hi, thi + tm);
    }
    out->edges.emplace_back(vx[e.a].v, vx[e.b].v);
    ++cur.count;
    last_b = e.b;
  }
  close();
}

// Lists each chunk in every strip its frame longitudes reach (strips 0..n).
void IndexByStrip(int n, double da, Shoreline* s) {
  s->strip_start.assign(size_t(n) + 2, 0);
  auto strip_range = [&](const Chunk& c, int* r0, int* r1) {
    *r0 = std::clamp(static_cast<int>(std::floor((c.a_lo - kEpsA) / da)), 0, n);
    *r1 = std::clamp(static_cast<int>(std::floor((c.a_hi + kEpsA) / da)), 0, n);
  };
  for (const Chunk& c : s->chunks) {
    int r0, r1;
    strip_range(c, &r0, &r1);
    for (int r = r0; r <= r1; ++r) ++s->strip_start[r + 1];
  }
  for (int r = 0; r <= n; ++r) s->strip_start[r + 1] += s->strip_start[r];
  s->strip_chunks.resize(s->strip_start[n + 1]);
  std::vector<uint32_t> fill(s->strip_start.begin(), s->strip_start.end() - 1);
  for (uint32_t ci = 0; ci < s->chunks.size(); ++ci) {
    int r0, r1;
    strip_range(s->chunks[ci], &r0, &r1);
    for (int r = r0; r <= r1; ++r) s->strip_chunks[fill[r]++] = ci;
  }
}

// A chunk as strip r sees it: its range of s = (a - r da) / da and the great-circle factors
// w(s) = sin(da (1 - s)) / sin(da), v(s) = sin(da s) / sin(da) and cos(da s) at both ends.
struct StripChunk {
  double s_lo, s_hi, w_lo, v_lo, w_hi, v_hi, cos_lo, cos_hi;
  const Chunk* c;
};

std::vector<StripChunk> StripChunks(const Shoreline& shore, int r, double da, double sin_da) {
  const uint32_t c_begin = shore.strip_start[r], c_end = shore.strip_start[r + 1];
  std::vector<StripChunk> sc;
  sc.reserve(c_end - c_begin);
  for (uint32_t k = c_begin; k < c_end; ++k) {
    const Chunk& c = shore.chunks[shore.strip_chunks[k]];
    StripChunk s;
    s.s_lo = std::clamp((c.a_lo - kEpsA - r * da) / da, 0.0, 1.0);
    s.s_hi = std::clamp((c.a_hi + kEpsA - r * da) / da, 0.0, 1.0);
    s.w_lo = std::sin(da * (1 - s.s_lo)) / sin_da;
    s.v_lo = std::sin(da * s.s_lo) / sin_da;
    s.w_hi = std::sin(da * (1 - s.s_hi)) / sin_da;
    s.v_hi = std::sin(da * s.s_hi) / sin_da;
    s.cos_lo = std::cos(da * s.s_lo);
    s.cos_hi = std::cos(da * s.s_hi);
    s.c = &c;
    sc.push_back(s);
  }
  return sc;
}

// The destinations j0..j1 (within j0..j1 as given) whose arcs from a source at t_i = ti can
// meet chunk s's box: the image of the box under g(s, T) = (T - t_i w(s)) / v(s), whose
// extremes lie at the box's corners or at the interior turning point t_i = T cos(da s). For the
// finish (one destination at T = 0) false when it cannot be met.
bool CandidateDestinations(const StripChunk& s, double ti, double da, double sin_da, bool to_finish,
                           const std::vector<double>& tan_c, int* j0, int* j1) {
  double lo = kInf, hi = -kInf;
  bool all = false;
  auto take = [&](double w, double v, double T) {
    const double num = T - ti * w;
    if (v <= 1e-300) {
      if (num > 0) {
        hi = kInf;
      } else if (num < 0) {
        lo = -kInf;
      } else {
        all = true;
      }
      return;
    }
    const double gv = num / v;
    lo = std::min(lo, gv);
    hi = std::max(hi, gv);
  };
  for (double T : {s.c->t_lo, s.c->t_hi}) {
    take(s.w_lo, s.v_lo, T);
    take(s.w_hi, s.v_hi, T);
    if (T != 0) {  // interior turning point where t_i = T cos(da s)
      const double ratio = ti / T;
      if (ratio >= s.cos_hi && ratio <= s.cos_lo) {
        const double ss = std::acos(std::min(1.0, ratio)) / da;
        take(std::sin(da * (1 - ss)) / sin_da, std::sin(da * ss) / sin_da, T);
      }
    }
  }
  if (all) return true;
  if (to_finish) return lo <= 0.0 && hi >= 0.0;
  *j0 = std::max(
      *j0, static_cast<int>(std::lower_bound(tan_c.begin(), tan_c.end(), lo) - tan_c.begin()));
  *j1 = std::min(
      *j1, static_cast<int>(std::upper_bound(tan_c.begin(), tan_c.end(), hi) - tan_c.begin()) - 1);
  return true;
}

}  // namespace

// What Build's strips share: the grid, the mask, the shoreline and the geometry.
struct GridLand::BuildState {
  const RouteGrid& grid;
  const LandMask& mask;
  int n, m, centre;
  double da, sin_da;
  Shoreline shore;
  std::vector<double> tan_c;    // tan of each node index's cross-track angle
  std::vector<double> longest;  // longest arc from each source index, nm
  LazyNodeVectors node_vec;
  Vec3 vs, vf;  // start and finish
  std::vector<uint8_t> row;
  static constexpr int64_t kNone = -1, kAll = -2;
  int64_t start_offset = kNone;
};

// Flags the arcs of strip r: from S (r = 0) or the nodes of rank r - 1 to the nodes of rank r
// or F (r = n). A land source blocks its whole row; an arc into a land node is blocked; the
// other arcs are tested exactly against the strip's shoreline chunks when the source's
// clearance does not cover its longest arc. Rows with a blocked arc are stored in pool_.
Status GridLand::FlagStrip(int r, BuildState& st) {
  const RouteGrid& grid = st.grid;
  const int n = st.n, m = st.m;
  const bool from_start = r == 0, to_finish = r == n;
  const int sources = from_start ? 1 : m;
  auto dest_vec = [&](int j) -> const Vec3& { return to_finish ? st.vf : st.node_vec.At(r, j); };
  auto dest_land = [&](int j) -> bool {
    return to_finish ? finish_land_ : node_land_[size_t(r) * m + j] != 0;
  };
  bool any_dest_land = false;
  for (int j = 0; j < (to_finish ? 1 : m); ++j) any_dest_land |= dest_land(j);
  const std::vector<StripChunk> sc = StripChunks(st.shore, r, st.da, st.sin_da);
  std::vector<uint8_t>& row = st.row;

  for (int si = 0; si < sources; ++si) {
    const int i = from_start ? st.centre : si;
    // The row's destinations: j_lo..j_lo + dests - 1 (every node from S, F alone for the
    // finish), flag j at row[j - j_lo].
    const int j_lo = to_finish || from_start ? 0 : grid.arc_lo(i);
    const int dests = to_finish ? 1 : from_start ? m : grid.arc_width(i);
    const bool src_land = from_start ? start_land_ : node_land_[size_t(r - 1) * m + i] != 0;
    if (src_land) {
      if (from_start) {
        st.start_offset = BuildState::kAll;
      } else if (to_finish) {
        finish_[i] = 1;
      } else {
        row_offset_[size_t(r - 1) * m + i] = kAllBlocked;
      }
      continue;
    }
    const Vec3* source_vec = nullptr;  // A, once an arc is tested
    const double ti = from_start ? 0.0 : st.tan_c[i];
    std::fill(row.begin(), row.begin() + dests, 0);
    bool any = false;
    if (any_dest_land) {
      for (int j = j_lo; j < j_lo + dests; ++j) {
        if (dest_land(j)) row[j - j_lo] = 1, any = true;
      }
    }
    const double reach = to_finish    ? grid.finish_arc(i).distance_nm
                         : from_start ? *std::max_element(grid.start_row().distance_nm,
                                                          grid.start_row().distance_nm + m)
                                      : st.longest[i];
    if (!sc.empty() &&
        st.mask.ClearanceNm(from_start ? grid.start() : grid.node(r - 1, i)) < reach) {
      for (const StripChunk& s : sc) {
        int j0 = j_lo, j1 = j_lo + dests - 1;
        if (!CandidateDestinations(s, ti, st.da, st.sin_da, to_finish, st.tan_c, &j0, &j1)) {
          continue;
        }
        for (int j = j0; j <= j1; ++j) {
          if (row[j - j_lo]) continue;
          if (source_vec == nullptr) source_vec = from_start ? &st.vs : &st.node_vec.At(r - 1, i);
          const Vec3& A = *source_vec;
          const Vec3& B = dest_vec(j);
          const Vec3 nrm = Cross(A, B);
          ++arcs_tested_;
          const auto* e = &st.shore.edges[s.c->first];
          for (uint32_t q = 0; q < s.c->count; ++q) {
            if (GreatCircleArcsMeet(A, B, nrm, e[q].first, e[q].second)) {
              row[j - j_lo] = 1;
              any = true;
              ++blocked_arcs_;
              break;
            }
          }
        }
      }
    }
    if (!any) continue;
    if (to_finish) {
      finish_[i] = row[0];
      continue;
    }
    const int64_t off = static_cast<int64_t>(pool_.size());
    if (off + dests >= int64_t{kAllBlocked}) {
      return absl::ResourceExhaustedError(absl::StrFormat(
          "the land flags of a %d x %d grid exceed 4 GiB; use a coarser grid", n, m));
    }
    pool_.insert(pool_.end(), row.begin(), row.begin() + dests);
    if (from_start) {
      st.start_offset = off;
    } else {
      row_offset_[size_t(r - 1) * m + i] = static_cast<uint32_t>(off);
    }
  }
  return absl::OkStatus();
}

StatusOr<std::shared_ptr<const GridLand>> GridLand::Build(const RouteGrid& grid,
                                                          const LandMask& mask) {
  const auto t0 = std::chrono::steady_clock::now();
  const BoundingBox box = grid.bounding_box();
  if (!mask.ContainsBox(box)) {
    const BoundingBox e = mask.extent();
    return absl::FailedPreconditionError(absl::StrFormat(
        "the land mask covers lat %g..%g, lon %g..%g but the grid reaches lat %g..%g, lon "
        "%g..%g; build the mask for the grid's bounding box",
        e.lat_min_deg, e.lat_max_deg, e.lon_min_deg, e.lon_max_deg, box.lat_min_deg,
        box.lat_max_deg, box.lon_min_deg, box.lon_max_deg));
  }
  const int n = grid.ranks(), m = grid.nodes_per_rank(), centre = grid.centre();
  const double route_angle = grid.route_nm() / kEarthRadiusNm;
  const double da = route_angle / (n + 1);
  const double dc = grid.node_spacing_nm() / kEarthRadiusNm;
  StatusOr<RouteFrame> frame = ReproduceRouteFrame(grid, da, dc);
  if (!frame.ok()) return frame.status();

  auto land = std::shared_ptr<GridLand>(new GridLand());
  GridLand& g = *land;
  g.n_ = n;
  g.m_ = m;
  g.w_ = grid.cone_half_nodes();
  g.node_land_.resize(size_t(n) * m);
  for (int k = 0; k < n; ++k) {
    for (int j = 0; j < m; ++j) {
      const bool on = mask.IsLand(grid.node(k, j));
      g.node_land_[size_t(k) * m + j] = on;
      g.land_nodes_ += on;
    }
  }
  g.start_land_ = mask.IsLand(grid.start());
  g.finish_land_ = mask.IsLand(grid.finish());

  BuildState st{grid,
                mask,
                n,
                m,
                centre,
                da,
                std::sin(da),
                {},
                {},
                {},
                LazyNodeVectors(grid),
                VecFromLatLon(grid.start()),
                VecFromLatLon(grid.finish()),
                std::vector<uint8_t>(std::max(m, grid.row_stride()))};
  const double c_lim = std::min(DegToRad(89.0), centre * dc + 0.01);
  ChunkShoreline(mask.coastline(), *frame, box, route_angle, std::tan(c_lim), &st.shore);
  IndexByStrip(n, da, &st.shore);
  st.tan_c.resize(m);
  for (int j = 0; j < m; ++j) st.tan_c[j] = std::tan((j - centre) * dc);
  st.longest.assign(m, 0);
  for (int i = 0; i < m; ++i) {
    const double* d = grid.arc_distance_nm(i);
    st.longest[i] = *std::max_element(d, d + grid.arc_width(i));
  }

  g.row_offset_.assign(size_t(n) * m, kAllClear);
  g.finish_.assign(m, 0);
  g.all_blocked_.assign(std::max(m, grid.row_stride()), 1);
  for (int r = 0; r <= n; ++r) {
    if (Status s = g.FlagStrip(r, st); !s.ok()) return s;
  }
  if (st.start_offset == BuildState::kAll)
    g.start_row_ = g.all_blocked_.data();
  else if (st.start_offset >= 0)
    g.start_row_ = g.pool_.data() + st.start_offset;
  g.build_ms_ =
      std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count();
  return std::shared_ptr<const GridLand>(std::move(land));
}

size_t GridLand::MemoryBytes() const {
  return sizeof(*this) + node_land_.capacity() + pool_.capacity() + all_blocked_.capacity() +
         row_offset_.capacity() * sizeof(uint32_t) + finish_.capacity();
}

}  // namespace wxroute
