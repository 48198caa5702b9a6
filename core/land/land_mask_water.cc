// LandMask's water connectivity and snapping to connected water (docs/land.md, "Connected
// water").
#include <algorithm>
#include <chrono>
#include <cmath>
#include <limits>
#include <numeric>
#include <optional>
#include <string>

#include "absl/strings/str_format.h"
#include "core/common/units.h"
#include "core/land/land_mask.h"

namespace wxroute {

const char* SnapReasonText(SnapReason reason) {
  switch (reason) {
    case SnapReason::kNone:
      return "at sea";
    case SnapReason::kOnLand:
      return "on land";
    case SnapReason::kEnclosedWater:
      return "in enclosed water";
  }
  return "at sea";
}

const char* SnapReasonName(SnapReason reason) {
  switch (reason) {
    case SnapReason::kNone:
      return "none";
    case SnapReason::kOnLand:
      return "on_land";
    case SnapReason::kEnclosedWater:
      return "enclosed_water";
  }
  return "none";
}

SnapReason SnapReasonFromName(std::string_view name) {
  if (name == "none") return SnapReason::kNone;
  if (name == "enclosed_water") return SnapReason::kEnclosedWater;
  return SnapReason::kOnLand;
}

namespace {

// Sub-cells of about a quarter of the resolution's base cell (0.25 nm at i).
double FineNm(CoastResolution r) {
  switch (r) {
    case CoastResolution::kCrude:
      return 2.0;
    case CoastResolution::kLow:
      return 0.75;
    case CoastResolution::kIntermediate:
      return 0.25;
    case CoastResolution::kHigh:
      return 0.125;
    case CoastResolution::kFull:
      return 0.0625;
  }
  return 0.25;
}

constexpr double kShoreOffsetNm = 0.01;  // as Coastline::NearestSea
constexpr double kMaxSnapLimitNm = 500;

class UnionFind {
 public:
  explicit UnionFind(size_t n) : parent_(n) { std::iota(parent_.begin(), parent_.end(), 0); }
  int32_t Find(int32_t x) {
    while (parent_[x] != x) {
      parent_[x] = parent_[parent_[x]];
      x = parent_[x];
    }
    return x;
  }
  void Join(int32_t a, int32_t b) {
    a = Find(a);
    b = Find(b);
    if (a != b) parent_[std::max(a, b)] = std::min(a, b);
  }

 private:
  std::vector<int32_t> parent_;
};

}  // namespace

struct LandMask::Water {
  int k = 1;
  int cols = 0;
  double sub_dlat = 0, sub_dlon = 0;
  // Raster cells by row (CSR over rows): the runs of sea cells (no shoreline) [c0, c1) with
  // their component, and the coast cells by column; a coast cell's slot is its index in
  // coast_col. Every other cell is land. (No per-cell array: a few runs per row.)
  struct Run {
    int32_t c0, c1;
    int32_t label;   // the run's own node id
    int32_t coarse;  // its component among sea cells only (first stage)
    int32_t comp;    // its component in the whole graph (second stage)
  };
  std::vector<uint32_t> run_start;  // rows + 1
  std::vector<Run> runs;
  std::vector<uint32_t> coast_start;  // rows + 1
  std::vector<int32_t> coast_col;
  std::vector<int32_t> coast_row;  // per slot
  // Per coast-cell slot, k x k sub-cells (row-major from the south-west): the component or -1
  // (the centre is land).
  std::vector<int32_t> sub;
  // Per slot, k x k flags: a level-1 shoreline passes through the sub-cell.
  std::vector<uint8_t> shore;
  std::vector<uint8_t> open;         // per component id (second stage)
  std::vector<uint8_t> coarse_open;  // per first-stage component: reaches the raster's edge
  double runs_ms = 0, build_ms = 0;

  // The run holding sea cell (r, c), or nullptr (land or coast).
  const Run* RunAt(int r, int c) const {
    const auto b = runs.begin() + run_start[r], e = runs.begin() + run_start[r + 1];
    const auto it = std::upper_bound(b, e, c, [](int x, const Run& run) { return x < run.c0; });
    if (it == b) return nullptr;
    const Run& run = *(it - 1);
    return c < run.c1 ? &run : nullptr;
  }

  // Cell (r, c): >= 0 the component of a sea cell, -1 land, <= -2 the coast cell of slot
  // -(v + 2).
  int32_t Cell(int r, int c) const {
    {
      const auto b = coast_col.begin() + coast_start[r], e = coast_col.begin() + coast_start[r + 1];
      const auto it = std::lower_bound(b, e, c);
      if (it != e && *it == c) return -(static_cast<int32_t>(it - coast_col.begin()) + 2);
    }
    const Run* run = RunAt(r, c);
    return run ? run->comp : -1;
  }
  // Sub-cell (R, C) in raster sub-cell coordinates (0 <= R < rows k, 0 <= C < cols k).
  int32_t Slot(int R, int C) const {
    const int32_t v = Cell(R / k, C / k);
    return v <= -2 ? -(v + 2) : -1;
  }
  size_t SubIndex(int32_t slot, int R, int C) const {
    return size_t(slot) * k * k + size_t(R % k) * k + C % k;
  }
  // The component of sub-cell (R, C): its sea cell's, its own in a coast cell, -1 on land.
  int32_t Comp(int R, int C) const {
    const int32_t v = Cell(R / k, C / k);
    if (v >= -1) return v;
    return sub[SubIndex(-(v + 2), R, C)];
  }
  bool Shore(int R, int C) const {
    const int32_t s = Slot(R, C);
    return s >= 0 && shore[SubIndex(s, R, C)] != 0;
  }
};

const LandMask::Water& LandMask::EnsureRuns() const {
  std::call_once(water_once_, [this] {
    auto w = std::make_shared<Water>();
    BuildRuns(w.get());
    water_ = std::move(w);
    water_runs_built_.store(true, std::memory_order_release);
  });
  return *water_;
}

const LandMask::Water& LandMask::EnsureWater() const {
  EnsureRuns();
  std::call_once(fine_once_, [this] {
    BuildWater(water_.get());
    water_built_.store(true, std::memory_order_release);
  });
  return *water_;
}

bool LandMask::InOpenSeaCell(const LatLon& p) const {
  int r, c;
  if (!std::isfinite(p.lat_deg) || !std::isfinite(p.lon_deg) || !Cell(p, &r, &c)) return false;
  const Water& w = EnsureRuns();
  const Water::Run* run = w.RunAt(r, c);
  return run != nullptr && w.coarse_open[run->coarse] != 0;
}

int LandMask::water_subcells() const { return EnsureWater().k; }
double LandMask::water_build_ms() const {
  if (water_built_.load(std::memory_order_acquire)) return water_->build_ms;
  return water_runs_built_.load(std::memory_order_acquire) ? water_->runs_ms : 0.0;
}

size_t LandMask::WaterMemoryBytes() const {
  if (!water_runs_built_.load(std::memory_order_acquire)) return 0;
  return sizeof(Water) + water_->runs.capacity() * sizeof(Water::Run) +
         (water_->run_start.capacity() + water_->coast_start.capacity()) * sizeof(uint32_t) +
         (water_->coast_col.capacity() + water_->coast_row.capacity()) * sizeof(int32_t) +
         water_->sub.capacity() * sizeof(int32_t) + water_->shore.capacity() +
         water_->open.capacity();
}

void LandMask::BuildRuns(Water* w) const {
  const auto t0 = std::chrono::steady_clock::now();
  const int W = cols_ + 2;
  auto is_coast = [&](size_t i) { return (coast_bits_[i / 64] >> (i % 64)) & 1; };

  // Sea cells: runs along each row, joined to the overlapping runs of the row below (4-connected
  // labelling in one sequential pass); coast cells get slots.
  w->cols = cols_;
  w->run_start.assign(1, 0);
  w->coast_start.assign(1, 0);
  struct RowRun {
    int c0, c1;
    int32_t id;
  };
  std::vector<RowRun> prev, cur;
  std::vector<std::pair<int32_t, int32_t>> run_joins;
  int32_t labels = 0;
  for (int r = 0; r < rows_; ++r) {
    cur.clear();
    const uint16_t* d = &dist_[size_t(r + 1) * W + 1];
    for (int c = 0; c < cols_;) {
      if (d[c] == 0) {  // land or coast (a coast cell's distance is 0 too)
        if (is_coast(size_t(r) * cols_ + c)) {
          w->coast_col.push_back(c);
          w->coast_row.push_back(r);
        }
        ++c;
        continue;
      }
      const int c0 = c;
      while (c < cols_ && d[c] != 0) ++c;
      cur.push_back({c0, c, labels});
      w->runs.push_back({c0, c, labels, labels, labels});
      ++labels;
    }
    w->run_start.push_back(static_cast<uint32_t>(w->runs.size()));
    w->coast_start.push_back(static_cast<uint32_t>(w->coast_col.size()));
    // Overlaps with the previous row's runs (both lists are sorted by column).
    size_t j = 0;
    for (const RowRun& run : cur) {
      while (j < prev.size() && prev[j].c1 <= run.c0) ++j;
      for (size_t q = j; q < prev.size() && prev[q].c0 < run.c1; ++q) {
        run_joins.push_back({run.id, prev[q].id});
      }
    }
    std::swap(prev, cur);
  }
  // First-stage components: sea cells side by side; open where a run touches the raster's edge.
  UnionFind uf(size_t(labels) + 1);
  const int32_t open_node = labels;
  for (const auto& [a, b] : run_joins) uf.Join(a, b);
  for (int r = 0; r < rows_; ++r) {
    for (uint32_t i = w->run_start[r]; i < w->run_start[r + 1]; ++i) {
      const Water::Run& run = w->runs[i];
      if (r == 0 || r == rows_ - 1 || run.c0 == 0 || run.c1 == cols_) uf.Join(run.label, open_node);
    }
  }
  w->coarse_open.assign(size_t(labels) + 1, 0);
  const int32_t open_root = uf.Find(open_node);
  for (Water::Run& run : w->runs) {
    run.coarse = uf.Find(run.label);
    if (run.coarse == open_root) w->coarse_open[run.coarse] = 1;
  }
  w->runs_ms =
      std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count();
}

void LandMask::BuildWater(Water* w) const {
  const auto t0 = std::chrono::steady_clock::now();
  const Coastline& coast = *coast_;
  const int k =
      std::clamp(static_cast<int>(std::lround(cell_nm_ / FineNm(coast.resolution()))), 1, 16);
  w->k = k;
  w->sub_dlat = dlat_ / k;
  w->sub_dlon = dlon_ / k;
  const int32_t labels = static_cast<int32_t>(w->runs.size());
  const int32_t slots = static_cast<int32_t>(w->coast_col.size());

  // Sub-cells of coast cells: water at the centre, and shoreline flags.
  const size_t kk = size_t(k) * k;
  w->sub.assign(size_t(slots) * kk, -1);
  w->shore.assign(size_t(slots) * kk, 0);
  std::vector<uint8_t> water(size_t(slots) * kk, 0);
  for (int32_t slot = 0; slot < slots; ++slot) {
    const int r = w->coast_row[slot], c = w->coast_col[slot];
    const size_t base = size_t(slot) * kk;
    for (int a = 0; a < k; ++a) {
      for (int b = 0; b < k; ++b) {
        const LatLon centre{lat0_ + (r * k + a + 0.5) * w->sub_dlat,
                            lon0_ + (c * k + b + 0.5) * w->sub_dlon};
        water[base + size_t(a) * k + b] = coast.IsLand(centre) ? 0 : 1;
      }
    }
  }
  const int Rn = rows_ * k, Cn = cols_ * k;
  {
    const auto& vx = coast.vertices();
    for (const CoastEdge& e : coast.edges()) {
      if (e.level != 1) continue;
      const CoastVertex& p = vx[e.a];
      const CoastVertex& q = vx[e.b];
      ForEachEdgeCell(p, q, k, [&](int R, int C) {
        const int32_t slot = w->Slot(R, C);
        if (slot >= 0) w->shore[w->SubIndex(slot, R, C)] = 1;
      });
    }
  }

  // Join: node ids are the sea-cell labels, then the sub-cells, then "open" (the raster's edge).
  const int32_t open_node = labels + static_cast<int32_t>(size_t(slots) * kk);
  UnionFind uf(size_t(open_node) + 1);
  for (const Water::Run& run : w->runs) {
    uf.Join(run.label, run.coarse);
    if (w->coarse_open[run.coarse]) uf.Join(run.label, open_node);
  }
  auto centre = [&](int R, int C) -> LatLon {
    return {lat0_ + (R + 0.5) * w->sub_dlat, lon0_ + (C + 0.5) * w->sub_dlon};
  };
  auto node = [&](int R, int C) -> int32_t {  // -1 for land
    const int32_t v = w->Cell(R / k, C / k);
    if (v >= 0) return v;
    if (v == -1) return -1;
    const size_t i = w->SubIndex(-(v + 2), R, C);
    return water[i] ? labels + static_cast<int32_t>(i) : -1;
  };
  for (int32_t slot = 0; slot < slots; ++slot) {
    const int r = w->coast_row[slot], c = w->coast_col[slot];
    for (int a = 0; a < k; ++a) {
      for (int b = 0; b < k; ++b) {
        const int R = r * k + a, C = c * k + b;
        const int32_t self = node(R, C);
        if (self < 0) continue;
        const bool self_shore = w->Shore(R, C);
        constexpr int kDr[4] = {0, 1, 0, -1}, kDc[4] = {1, 0, -1, 0};
        for (int d = 0; d < 4; ++d) {
          const int R2 = R + kDr[d], C2 = C + kDc[d];
          if (R2 < 0 || R2 >= Rn || C2 < 0 || C2 >= Cn) {
            uf.Join(self, open_node);
            continue;
          }
          const bool other_coast = w->Slot(R2, C2) >= 0;
          // Pairs of sub-cells are joined from one side (east and north); a sea cell from
          // every side.
          if (other_coast && d >= 2) continue;
          const int32_t other = node(R2, C2);
          if (other < 0) continue;
          if (self_shore || w->Shore(R2, C2)) {
            if (coast.SegmentCrossesLand(centre(R, C), centre(R2, C2))) continue;
          }
          uf.Join(self, other);
        }
      }
    }
  }
  // Component ids are the roots.
  w->open.assign(size_t(open_node) + 1, 0);
  const int32_t open_root = uf.Find(open_node);
  for (Water::Run& run : w->runs) run.comp = uf.Find(run.label);
  for (size_t i = 0; i < w->sub.size(); ++i) {
    if (water[i]) w->sub[i] = uf.Find(labels + static_cast<int32_t>(i));
  }
  for (int32_t n = 0; n <= open_node; ++n) {
    if (uf.Find(n) == open_root) w->open[n] = 1;
  }
  w->build_ms =
      w->runs_ms +
      std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count();
}

int32_t LandMask::WaterComponent(const LatLon& p) const {
  int r, c;
  if (!std::isfinite(p.lat_deg) || !std::isfinite(p.lon_deg) || !Cell(p, &r, &c)) return -1;
  const Water& w = EnsureWater();
  const int32_t v = w.Cell(r, c);
  if (v >= -1) return v;
  // In a coast cell: the sub-cell holding p or one near it, joined to p by a clear line.
  const int k = w.k;
  const double y = (p.lat_deg - lat0_) / w.sub_dlat;
  const double x = (lon0_ + Wrap360(p.lon_deg - lon0_) - lon0_) / w.sub_dlon;
  const int R = std::clamp(static_cast<int>(y), 0, rows_ * k - 1);
  const int C = std::clamp(static_cast<int>(x), 0, cols_ * k - 1);
  if (w.Comp(R, C) >= 0 && !w.Shore(R, C)) return w.Comp(R, C);
  struct Candidate {
    double d2;
    int R, C;
  };
  // The 5 x 5 sub-cells around p: a point 0.01 nm off the tip of a narrow inlet may have no
  // water centre in the 3 x 3.
  std::vector<Candidate> near;
  for (int dr = -2; dr <= 2; ++dr) {
    for (int dc = -2; dc <= 2; ++dc) {
      const int R2 = R + dr, C2 = C + dc;
      if (R2 < 0 || R2 >= rows_ * k || C2 < 0 || C2 >= cols_ * k) continue;
      if (w.Comp(R2, C2) < 0) continue;
      const double ey = R2 + 0.5 - y, ex = C2 + 0.5 - x;
      near.push_back({ey * ey + ex * ex, R2, C2});
    }
  }
  std::sort(near.begin(), near.end(),
            [](const Candidate& a, const Candidate& b) { return a.d2 < b.d2; });
  for (const Candidate& n : near) {
    const LatLon centre{lat0_ + (n.R + 0.5) * w.sub_dlat, lon0_ + (n.C + 0.5) * w.sub_dlon};
    if (!coast_->SegmentCrossesLand(p, centre)) return w.Comp(n.R, n.C);
  }
  return -1;
}

bool LandMask::ComponentIsOpen(int32_t component) const {
  if (component < 0) return false;
  const Water& w = EnsureWater();
  return size_t(component) < w.open.size() && w.open[component] != 0;
}

StatusOr<SeaSnap> LandMask::SnapToConnectedSea(const LatLon& p, double max_nm,
                                               int32_t also_connected) const {
  if (!std::isfinite(p.lat_deg) || !std::isfinite(p.lon_deg)) {
    return InvalidArgument("the point (%g, %g) is not a finite position", p.lat_deg, p.lon_deg);
  }
  if (!std::isfinite(max_nm) || max_nm < 0 || max_nm > kMaxSnapLimitNm) {
    return InvalidArgument("snap limit %g nm is not allowed; use 0 to %g nm", max_nm,
                           kMaxSnapLimitNm);
  }
  int pr, pc;
  if (!Cell(p, &pr, &pc)) {
    const BoundingBox e = extent();
    return InvalidArgument(
        "the point (%.4f, %.4f) is outside the land raster (lat %g..%g, lon %g..%g)", p.lat_deg,
        p.lon_deg, e.lat_min_deg, e.lat_max_deg, e.lon_min_deg, e.lon_max_deg);
  }
  if (InOpenSeaCell(p)) return SeaSnap{p, p, 0, SnapReason::kNone};
  const Water& w = EnsureWater();
  auto allowed = [&](int32_t comp) {
    return comp >= 0 && (w.open[comp] != 0 || comp == also_connected);
  };
  SeaSnap snap{p, p, 0, SnapReason::kNone};
  const bool land = IsLand(p);
  if (!land && allowed(WaterComponent(p))) return snap;
  snap.reason = land ? SnapReason::kOnLand : SnapReason::kEnclosedWater;

  // The nearest allowed water within max_nm: a sea cell's nearest point or a water sub-cell's
  // centre. Also the nearest water of any kind, for the message.
  const double px = lon0_ + Wrap360(p.lon_deg - lon0_);  // p's longitude in the raster's frame
  const double cos_lat = std::max(0.02, std::cos(DegToRad(p.lat_deg)));
  const int nr = static_cast<int>(std::ceil(max_nm / (dlat_ * 60))) + 1;
  const int nc = static_cast<int>(std::ceil(max_nm / (dlon_ * 60 * cos_lat))) + 1;
  double best = max_nm, any = std::numeric_limits<double>::infinity();
  std::optional<LatLon> best_point;
  const int k = w.k;
  for (int r = std::max(0, pr - nr); r <= std::min(rows_ - 1, pr + nr); ++r) {
    for (int c = std::max(0, pc - nc); c <= std::min(cols_ - 1, pc + nc); ++c) {
      const int32_t v = w.Cell(r, c);
      if (v == -1) continue;
      if (v >= 0) {
        const double inset = 1e-6;
        const LatLon q{
            std::clamp(p.lat_deg, lat0_ + (r + inset) * dlat_, lat0_ + (r + 1 - inset) * dlat_),
            std::clamp(px, lon0_ + (c + inset) * dlon_, lon0_ + (c + 1 - inset) * dlon_)};
        const double d = HaversineNm(p, q);
        any = std::min(any, d);
        if (d < best && allowed(v)) {
          best = d;
          best_point = q;
        }
        continue;
      }
      for (int a = 0; a < k; ++a) {
        for (int b = 0; b < k; ++b) {
          const int32_t comp = w.Comp(r * k + a, c * k + b);
          if (comp < 0) continue;
          const LatLon q{lat0_ + (r * k + a + 0.5) * w.sub_dlat,
                         lon0_ + (c * k + b + 0.5) * w.sub_dlon};
          const double d = HaversineNm(p, q);
          any = std::min(any, d);
          if (d < best && allowed(comp)) {
            best = d;
            best_point = q;
          }
        }
      }
    }
  }
  if (!best_point) {
    const std::string also = also_connected >= 0 ? " or to the other end of the route" : "";
    std::string nearest;
    if (snap.reason == SnapReason::kOnLand && std::isfinite(any)) {
      nearest = absl::StrFormat("; the nearest water, %.2f nm away, is enclosed", any);
    }
    return absl::FailedPreconditionError(absl::StrFormat(
        "the point (%.4f, %.4f) is %s at %s resolution and no water connected to the open "
        "sea%s lies within %g nm%s; give a point in open water or a larger snap distance (at "
        "most 50 nm)",
        p.lat_deg, p.lon_deg, SnapReasonText(snap.reason),
        CoastResolutionName(coast_->resolution()), also, max_nm, nearest));
  }

  // From that water towards p as far as a straight line stays off land, less 0.01 nm.
  const LatLon q0 = *best_point;
  const double dlon = Wrap180(px - q0.lon_deg);
  auto along = [&](double t) -> LatLon {
    return {q0.lat_deg + t * (p.lat_deg - q0.lat_deg), q0.lon_deg + t * dlon};
  };
  double lo = 0, hi = 1;
  if (!land && !coast_->SegmentCrossesLand(q0, p)) return SeaSnap{p, p, 0, SnapReason::kNone};
  for (int it = 0; it < 30; ++it) {
    const double mid = 0.5 * (lo + hi);
    if (coast_->SegmentCrossesLand(q0, along(mid))) {
      hi = mid;
    } else {
      lo = mid;
    }
  }
  const double length = HaversineNm(q0, p);
  const double t = length > 0 ? std::max(0.0, lo - kShoreOffsetNm / length) : 0.0;
  LatLon to = along(t);
  // The exact nearest sea point (Coastline::NearestSea) when it lies in allowed water and is
  // nearer: the sub-cell search above is within about a sub-cell of it.
  if (land) {
    auto exact = coast_->NearestSea(p, max_nm);
    if (exact.ok() && allowed(WaterComponent(*exact)) &&
        HaversineNm(p, *exact) < HaversineNm(p, to)) {
      to = *exact;
    }
  }
  to.lon_deg = p.lon_deg + Wrap180(to.lon_deg - p.lon_deg);  // p's longitude convention
  snap.to = to;
  snap.distance_nm = HaversineNm(p, to);
  return snap;
}

}  // namespace wxroute
