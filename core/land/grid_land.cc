#include "core/land/grid_land.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <limits>

#include "core/common/units.h"

namespace wxroute {
namespace {

constexpr int kChunkEdges = 8;
constexpr double kInf = std::numeric_limits<double>::infinity();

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

}  // namespace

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

  // The route frame, as RouteGrid::Build makes it; checked against the nodes.
  const Vec3 e1 = VecFromLatLon(grid.start());
  const Vec3 pole = Normalized(Cross(e1, VecFromLatLon(grid.finish())));
  const Vec3 e2 = Cross(pole, e1);
  auto frame = [&](const Vec3& v) -> FramePoint {
    const double x = Dot(v, e1), y = Dot(v, e2), z = Dot(v, pole);
    return {std::atan2(y, x), z / std::hypot(x, y)};
  };
  for (int k : {0, n - 1}) {
    for (int j : {0, centre, m - 1}) {
      const FramePoint f = frame(VecFromLatLon(grid.node(k, j)));
      if (std::fabs(f.a - (k + 1) * da) > 1e-9 ||
          std::fabs(std::atan(f.t) - (j - centre) * dc) > 1e-9) {
        return absl::InternalError(absl::StrFormat(
            "land: node (%d, %d) is at frame (%.12f, %.12f), expected (%.12f, %.12f)", k, j, f.a,
            std::atan(f.t), (k + 1) * da, (j - centre) * dc));
      }
    }
  }

  auto land = std::shared_ptr<GridLand>(new GridLand());
  GridLand& g = *land;
  g.n_ = n;
  g.m_ = m;
  g.w_ = grid.cone_half_nodes();

  // Nodes. Their unit vectors are needed only by the exact arc tests (a few per cent of the
  // nodes), so they are computed when first asked for.
  // Left uninitialised (most of it is never written, and zeroing it cost page faults).
  std::unique_ptr<Vec3[]> vec(new Vec3[size_t(n) * m]);
  std::vector<uint8_t> vec_done(size_t(n) * m, 0);
  auto node_vec = [&](int k, int j) -> const Vec3& {
    const size_t q = size_t(k) * m + j;
    if (!vec_done[q]) {
      vec[q] = VecFromLatLon(grid.node(k, j));
      vec_done[q] = 1;
    }
    return vec[q];
  };
  g.node_land_.resize(size_t(n) * m);
  for (int k = 0; k < n; ++k) {
    for (int j = 0; j < m; ++j) {
      const LatLon p = grid.node(k, j);
      const bool on = mask.IsLand(p);
      g.node_land_[size_t(k) * m + j] = on;
      g.land_nodes_ += on;
    }
  }
  g.start_land_ = mask.IsLand(grid.start());
  g.finish_land_ = mask.IsLand(grid.finish());
  const Vec3 vs = VecFromLatLon(grid.start()), vf = VecFromLatLon(grid.finish());

  std::vector<double> tan_c(m);
  for (int j = 0; j < m; ++j) tan_c[j] = std::tan((j - centre) * dc);

  // Shoreline chunks by strip. Strip r lies between frame meridians r da and (r + 1) da: rank
  // r - 1 (S for r = 0) to rank r (F for r = n).
  const Coastline& coast = mask.coastline();
  const auto& vx = coast.vertices();
  const auto& ed = coast.edges();
  const double c_lim = std::min(DegToRad(89.0), centre * dc + 0.01);
  const double t_lim = std::tan(c_lim);
  std::vector<FramePoint> fp(vx.size(), FramePoint{kInf, 0});
  std::vector<uint8_t> fp_done(vx.size(), 0);
  auto frame_of = [&](uint32_t vi) -> const FramePoint& {
    if (!fp_done[vi]) {
      fp[vi] = frame(vx[vi].v);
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
  std::vector<Chunk> chunks;
  std::vector<std::pair<Vec3, Vec3>> chunk_edges;
  const double eps_a = 1e-9;
  const double margin_rad = 0.001 / kEarthRadiusNm;  // 0.001 nm of slack on every box
  Chunk cur{};
  bool open = false;
  uint32_t last_b = std::numeric_limits<uint32_t>::max();
  auto close = [&]() {
    if (open) chunks.push_back(cur);
    open = false;
  };
  for (const CoastEdge& e : ed) {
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
    if (ahi - alo > kPi || ahi < -eps_a || alo > route_angle + eps_a ||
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
      cur = {alo, ahi, tlo - tm, thi + tm, static_cast<uint32_t>(chunk_edges.size()), 0};
      open = true;
    } else {
      cur.a_lo = std::min(cur.a_lo, alo);
      cur.a_hi = std::max(cur.a_hi, ahi);
      cur.t_lo = std::min(cur.t_lo, tlo - tm);
      cur.t_hi = std::max(cur.t_hi, thi + tm);
    }
    chunk_edges.emplace_back(vx[e.a].v, vx[e.b].v);
    ++cur.count;
    last_b = e.b;
  }
  close();
  std::vector<uint32_t> strip_start(size_t(n) + 2, 0), strip_chunks;
  auto strip_range = [&](const Chunk& c, int* r0, int* r1) {
    *r0 = std::clamp(static_cast<int>(std::floor((c.a_lo - eps_a) / da)), 0, n);
    *r1 = std::clamp(static_cast<int>(std::floor((c.a_hi + eps_a) / da)), 0, n);
  };
  for (const Chunk& c : chunks) {
    int r0, r1;
    strip_range(c, &r0, &r1);
    for (int r = r0; r <= r1; ++r) ++strip_start[r + 1];
  }
  for (int r = 0; r <= n; ++r) strip_start[r + 1] += strip_start[r];
  strip_chunks.resize(strip_start[n + 1]);
  {
    std::vector<uint32_t> fill(strip_start.begin(), strip_start.end() - 1);
    for (uint32_t ci = 0; ci < chunks.size(); ++ci) {
      int r0, r1;
      strip_range(chunks[ci], &r0, &r1);
      for (int r = r0; r <= r1; ++r) strip_chunks[fill[r]++] = ci;
    }
  }

  // Longest arc from each source index (rows of the table; finish_arc(i) for the finish).
  std::vector<double> longest(m, 0);
  for (int i = 0; i < m; ++i) {
    const double* d = grid.arc_distance_nm(i);
    longest[i] = *std::max_element(d, d + grid.arc_width(i));
  }

  constexpr int64_t kNone = -1, kAll = -2;
  g.row_offset_.assign(size_t(n) * m, kAllClear);
  int64_t start_offset = kNone;
  g.finish_.assign(m, 0);
  g.all_blocked_.assign(std::max(m, grid.row_stride()), 1);
  std::vector<uint8_t> row(std::max(m, grid.row_stride()));
  const double sin_da = std::sin(da);

  for (int r = 0; r <= n; ++r) {
    const bool from_start = r == 0, to_finish = r == n;
    const int sources = from_start ? 1 : m;
    // Destination j's unit vector, frame tangent and land flag.
    auto dest_vec = [&](int j) -> const Vec3& { return to_finish ? vf : node_vec(r, j); };
    auto dest_land = [&](int j) -> bool {
      return to_finish ? g.finish_land_ : g.node_land_[size_t(r) * m + j] != 0;
    };
    bool any_dest_land = false;
    for (int j = 0; j < (to_finish ? 1 : m); ++j) any_dest_land |= dest_land(j);
    const uint32_t c_begin = strip_start[r], c_end = strip_start[r + 1];

    // Per chunk in this strip: s range and the w, v factors at its ends.
    struct StripChunk {
      double s_lo, s_hi, w_lo, v_lo, w_hi, v_hi, cos_lo, cos_hi;
      const Chunk* c;
    };
    std::vector<StripChunk> sc;
    sc.reserve(c_end - c_begin);
    for (uint32_t k = c_begin; k < c_end; ++k) {
      const Chunk& c = chunks[strip_chunks[k]];
      StripChunk s;
      s.s_lo = std::clamp((c.a_lo - eps_a - r * da) / da, 0.0, 1.0);
      s.s_hi = std::clamp((c.a_hi + eps_a - r * da) / da, 0.0, 1.0);
      s.w_lo = std::sin(da * (1 - s.s_lo)) / sin_da;
      s.v_lo = std::sin(da * s.s_lo) / sin_da;
      s.w_hi = std::sin(da * (1 - s.s_hi)) / sin_da;
      s.v_hi = std::sin(da * s.s_hi) / sin_da;
      s.cos_lo = std::cos(da * s.s_lo);
      s.cos_hi = std::cos(da * s.s_hi);
      s.c = &c;
      sc.push_back(s);
    }

    for (int si = 0; si < sources; ++si) {
      const int i = from_start ? centre : si;
      // The row's destinations: j_lo..j_lo + dests - 1 (every node from S, F alone for the
      // finish), flag j at row[j - j_lo].
      const int j_lo = to_finish || from_start ? 0 : grid.arc_lo(i);
      const int dests = to_finish ? 1 : from_start ? m : grid.arc_width(i);
      const bool src_land = from_start ? g.start_land_ : g.node_land_[size_t(r - 1) * m + i] != 0;
      if (src_land) {
        if (from_start) {
          start_offset = kAll;
        } else if (to_finish) {
          g.finish_[i] = 1;
        } else {
          g.row_offset_[size_t(r - 1) * m + i] = kAllBlocked;
        }
        continue;
      }
      const Vec3* source_vec = nullptr;  // A, once an arc is tested
      const double ti = from_start ? 0.0 : tan_c[i];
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
                                        : longest[i];
      if (!sc.empty() &&
          mask.ClearanceNm(from_start ? grid.start() : grid.node(r - 1, i)) < reach) {
        for (const StripChunk& s : sc) {
          // Image of the chunk's box under g(s, T) = (T - t_i w(s)) / v(s).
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
          int j0 = j_lo, j1 = j_lo + dests - 1;
          if (!all) {
            if (to_finish) {
              if (!(lo <= 0.0 && hi >= 0.0)) continue;
            } else {
              j0 = std::max(j0, static_cast<int>(std::lower_bound(tan_c.begin(), tan_c.end(), lo) -
                                                 tan_c.begin()));
              j1 = std::min(j1, static_cast<int>(std::upper_bound(tan_c.begin(), tan_c.end(), hi) -
                                                 tan_c.begin()) -
                                    1);
            }
          }
          for (int j = j0; j <= j1; ++j) {
            if (row[j - j_lo]) continue;
            if (source_vec == nullptr) source_vec = from_start ? &vs : &node_vec(r - 1, i);
            const Vec3& A = *source_vec;
            const Vec3& B = dest_vec(j);
            const Vec3 nrm = Cross(A, B);
            ++g.arcs_tested_;
            const auto* e = &chunk_edges[s.c->first];
            for (uint32_t q = 0; q < s.c->count; ++q) {
              if (GreatCircleArcsMeet(A, B, nrm, e[q].first, e[q].second)) {
                row[j - j_lo] = 1;
                any = true;
                ++g.blocked_arcs_;
                break;
              }
            }
          }
        }
      }
      if (!any) continue;
      if (to_finish) {
        g.finish_[i] = row[0];
        continue;
      }
      const int64_t off = static_cast<int64_t>(g.pool_.size());
      if (off + dests >= int64_t{kAllBlocked}) {
        return absl::ResourceExhaustedError(absl::StrFormat(
            "the land flags of a %d x %d grid exceed 4 GiB; use a coarser grid", n, m));
      }
      g.pool_.insert(g.pool_.end(), row.begin(), row.begin() + dests);
      if (from_start) {
        start_offset = off;
      } else {
        g.row_offset_[size_t(r - 1) * m + i] = static_cast<uint32_t>(off);
      }
    }
  }

  if (start_offset == kAll)
    g.start_row_ = g.all_blocked_.data();
  else if (start_offset >= 0)
    g.start_row_ = g.pool_.data() + start_offset;
  g.build_ms_ =
      std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count();
  return std::shared_ptr<const GridLand>(std::move(land));
}

size_t GridLand::MemoryBytes() const {
  return sizeof(*this) + node_land_.capacity() + pool_.capacity() + all_blocked_.capacity() +
         row_offset_.capacity() * sizeof(uint32_t) + finish_.capacity();
}

}  // namespace wxroute
