#include "core/land/land_mask.h"

#include <algorithm>
#include <bit>
#include <chrono>
#include <cmath>
#include <condition_variable>
#include <limits>
#include <mutex>
#include <system_error>
#include <thread>

#include "core/common/units.h"

namespace wxroute {
namespace {

constexpr double kMaxClearanceNm = 500.0;
constexpr double kBulgeMarginDeg = 1.0;
constexpr uint16_t kFar = std::numeric_limits<uint16_t>::max();

double BaseCellNm(CoastResolution r) {
  switch (r) {
    case CoastResolution::kCrude:
      return 8.0;
    case CoastResolution::kLow:
      return 3.0;
    case CoastResolution::kIntermediate:
      return 1.0;
    case CoastResolution::kHigh:
      return 0.5;
    case CoastResolution::kFull:
      return 0.25;
  }
  return 1.0;
}

Vec3 Cross(const Vec3& a, const Vec3& b) {
  return {a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0]};
}
double Dot(const Vec3& a, const Vec3& b) { return a[0] * b[0] + a[1] * b[1] + a[2] * b[2]; }

// Largest ratio of the 3x3 chamfer distance (weights wx, wy, wd) to the planar distance on a
// lattice of spacing dx, dy.
double ChamferKappa(double dx, double dy, double wx, double wy, double wd) {
  double kappa = 1.0;
  for (int i = 0; i <= 4096; ++i) {
    const double t = i / 4096.0;
    kappa = std::max(kappa, ((1 - t) * wx + t * wd) / std::hypot(dx, t * dy));
    kappa = std::max(kappa, ((1 - t) * wy + t * wd) / std::hypot(t * dx, dy));
  }
  return kappa * (1 + 1e-3);  // sampling slack
}

// The box the coastline is loaded for: the raster's extent as a box ValidateBoundingBox accepts.
// The padding can take the west edge past -360 (a region at the -360 limit), and whole cells can
// make the extent a little wider than 360 degrees: the box is moved by whole turns and cut to 360
// degrees, which covers the same longitudes.
BoundingBox CoastlineBox(BoundingBox box) {
  if (box.lon_min_deg < -360) {
    const double turns = std::ceil((-360 - box.lon_min_deg) / 360);
    box.lon_min_deg += 360 * turns;
    box.lon_max_deg += 360 * turns;
  }
  box.lon_max_deg = std::min(box.lon_max_deg, box.lon_min_deg + 360);
  return box;
}

}  // namespace

Status LandMask::Validate(const BoundingBox& b, const LandMaskOptions& o) {
  if (Status s = ValidateBoundingBox(b, "land mask region"); !s.ok()) return s;
  if (!std::isfinite(o.cell_nm) || o.cell_nm < 0 || !std::isfinite(o.pad_nm) || o.pad_nm < 0 ||
      o.max_cells < 1000) {
    return InvalidArgument(
        "land mask options cell %g nm, pad %g nm, max %d cells are not valid; cell >= 0 (0 = "
        "from the resolution), pad >= 0, max cells >= 1000",
        o.cell_nm, o.pad_nm, o.max_cells);
  }
  if (o.threads < 1 || o.threads > 64) {
    return InvalidArgument("land mask threads %d is not allowed; use 1 to 64", o.threads);
  }
  return absl::OkStatus();
}

void LandMask::Layout(const BoundingBox& region, const LandMaskOptions& o, CoastResolution r,
                      LandMask* m) {
  const double lat0 = std::max(-90.0, region.lat_min_deg - o.pad_nm / 60.0);
  const double lat1 = std::min(90.0, region.lat_max_deg + o.pad_nm / 60.0);
  const double pole = std::min(89.0, std::max(std::fabs(lat0), std::fabs(lat1)));
  const double eq = (lat0 <= 0 && lat1 >= 0) ? 0.0 : std::min(std::fabs(lat0), std::fabs(lat1));
  const double cos_eq = std::max(0.02, std::cos(DegToRad(eq)));
  const double lon_pad = o.pad_nm / (60.0 * std::max(0.02, std::cos(DegToRad(pole))));
  double lon0 = region.lon_min_deg - lon_pad;
  double lon1 = region.lon_max_deg + lon_pad;
  if (lon1 - lon0 > 360.0) lon1 = lon0 + 360.0;
  double cell = o.cell_nm > 0 ? o.cell_nm : BaseCellNm(r);
  for (;;) {
    const double dlat = cell / 60.0, dlon = cell / (60.0 * cos_eq);
    const int64_t rows =
        std::max<int64_t>(1, static_cast<int64_t>(std::ceil((lat1 - lat0) / dlat)));
    const int64_t cols =
        std::max<int64_t>(1, static_cast<int64_t>(std::ceil((lon1 - lon0) / dlon)));
    if (rows * cols > o.max_cells) {
      cell *= std::sqrt(static_cast<double>(rows * cols) / o.max_cells) * 1.001;
      continue;
    }
    m->lat0_ = lat0;
    m->lon0_ = lon0;
    m->dlat_ = dlat;
    m->dlon_ = dlon;
    m->rows_ = static_cast<int>(rows);
    m->cols_ = static_cast<int>(cols);
    m->cell_nm_ = cell;
    m->inv_dlat_ = 1.0 / dlat;
    m->inv_dlon_ = 1.0 / dlon;
    return;
  }
}

StatusOr<std::shared_ptr<const LandMask>> LandMask::Build(CoastResolution r,
                                                          const BoundingBox& region,
                                                          const LandMaskOptions& options) {
  return BuildWith(r, region, options,
                   [r](const BoundingBox& extent) { return Coastline::Load(r, extent); });
}

StatusOr<std::shared_ptr<const LandMask>> LandMask::Build(std::shared_ptr<const Coastline> coast,
                                                          const BoundingBox& region,
                                                          const LandMaskOptions& options) {
  if (coast == nullptr) return InvalidArgument("land mask needs a coastline");
  const CoastResolution r = coast->resolution();
  return BuildWith(r, region, options,
                   [&coast](const BoundingBox&) -> StatusOr<std::shared_ptr<const Coastline>> {
                     return std::move(coast);
                   });
}

StatusOr<std::shared_ptr<const LandMask>> LandMask::BuildWith(
    CoastResolution r, const BoundingBox& region, const LandMaskOptions& options,
    const std::function<StatusOr<std::shared_ptr<const Coastline>>(const BoundingBox&)>& load) {
  if (Status s = Validate(region, options); !s.ok()) return s;
  auto mask = std::shared_ptr<LandMask>(new LandMask());
  Layout(region, options, r, mask.get());
  const BoundingBox ext = mask->extent();

  // The helper thread (threads >= 2): touch the raster's memory, run `alongside`, then wait for
  // the raster and compute the distance field. `stage` moves 0 -> 1 (rasterised: the distance
  // field may start) or -1 (failed: the helper stops).
  std::thread helper;
  std::mutex mu;
  std::condition_variable cv;
  int stage = 0;
  bool memory_ready = false;
  auto set_stage = [&](int v) {
    {
      std::lock_guard lock(mu);
      stage = v;
    }
    cv.notify_all();
  };
  struct Join {
    std::thread* t;
    std::function<void()> fail;
    ~Join() {
      if (t->joinable()) {
        fail();
        t->join();
      }
    }
  } join{&helper, [&] { set_stage(-1); }};
  if (options.threads > 1) {
    try {
      helper = std::thread([&] {
        mask->AllocateRaster();
        {
          std::lock_guard lock(mu);
          memory_ready = true;
        }
        cv.notify_all();
        if (options.alongside) options.alongside();
        std::unique_lock lock(mu);
        cv.wait(lock, [&] { return stage != 0; });
        if (stage < 0) return;
        lock.unlock();
        mask->DistanceTransform();
      });
    } catch (const std::system_error&) {
      // No thread to be had: everything on this one.
    }
  }
  StatusOr<std::shared_ptr<const Coastline>> coast = load(CoastlineBox(ext));
  if (!coast.ok()) return coast.status();
  if (*coast == nullptr) return InvalidArgument("land mask needs a coastline");
  const auto t0 = std::chrono::steady_clock::now();
  if (!(*coast)->CoversBox(ext)) {
    const BoundingBox c = (*coast)->covered();
    return absl::FailedPreconditionError(absl::StrFormat(
        "the coastline covers lat %g..%g, lon %g..%g but the land mask needs lat %g..%g, lon "
        "%g..%g (region plus %g nm); load the coastline for that box",
        c.lat_min_deg, c.lat_max_deg, c.lon_min_deg, c.lon_max_deg, ext.lat_min_deg,
        ext.lat_max_deg, ext.lon_min_deg, ext.lon_max_deg, options.pad_nm));
  }
  mask->coast_ = *std::move(coast);
  if (helper.joinable()) {
    std::unique_lock lock(mu);
    cv.wait(lock, [&] { return memory_ready; });
  } else {
    mask->AllocateRaster();
  }
  mask->Rasterise();
  if (!helper.joinable()) {
    mask->DistanceTransform();
  } else {
    // The water graph's first stage (InOpenSeaCell below) reads which cells are zero, before
    // the helper starts on the distance field; its second stage (EnsureWater) reads neither
    // the raster nor the distance field, only the first stage and the coastline.
    bool water = false;
    for (const LatLon& p : options.water_points) {
      water |= std::isfinite(p.lat_deg) && std::isfinite(p.lon_deg) && mask->Contains(p) &&
               !mask->InOpenSeaCell(p);
    }
    set_stage(1);
    if (water) mask->EnsureWater();
    helper.join();
  }
  mask->build_ms_ =
      std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count();
  return std::shared_ptr<const LandMask>(std::move(mask));
}

void LandMask::AllocateRaster() {
  dist_.assign(size_t(rows_ + 2) * (cols_ + 2), kFar);
  coast_bits_.assign((size_t(rows_) * cols_ + 63) / 64, 0);
}

void LandMask::Rasterise() {
  const Coastline& coast = *coast_;
  const double bs = coast.bin_size_deg();
  const double bh = bs / Coastline::kBands;
  const int W = cols_ + 2;
  const auto& vx = coast.vertices();
  const auto& ed = coast.edges();
  const double lon1 = lon0_ + cols_ * dlon_;
  std::vector<double> xs;

  // Centres: scan every raster row of every bin from the bin's west side (the path of
  // Coastline::LandParityAt, so the two agree bit for bit).
  for (const Coastline::Bin& bin : coast.bins()) {
    for (double shift : {0.0, -360.0, 360.0}) {
      const double west = bin.lon_w + shift;  // in the raster's frame
      if (west + bs <= lon0_ || west >= lon1) continue;
      const int c0 = std::max(0, static_cast<int>(std::ceil((west - lon0_) / dlon_ - 0.5)));
      const int c1 =
          std::min(cols_, static_cast<int>(std::ceil((west + bs - lon0_) / dlon_ - 0.5)));
      const int r0 = std::max(0, static_cast<int>(std::ceil((bin.lat_s - lat0_) / dlat_ - 0.5)));
      const int r1 =
          std::min(rows_, static_cast<int>(std::ceil((bin.lat_s + bs - lat0_) / dlat_ - 0.5)));
      if (c0 >= c1 || r0 >= r1) continue;
      for (int r = r0; r < r1; ++r) {
        const double y = lat0_ + (r + 0.5) * dlat_;
        bool land = bin.corner[0] >= 1;
        for (const auto& [wy, level] : bin.west) {
          if (wy > y) break;
          if (level == 1) land = !land;
        }
        xs.clear();
        const int b = std::clamp(static_cast<int>(std::floor((y - bin.lat_s) / bh)), 0,
                                 Coastline::kBands - 1);
        for (uint32_t k = bin.band_start[b]; k < bin.band_start[b + 1]; ++k) {
          const CoastEdge& e = ed[bin.band_edges[k]];
          if (e.level != 1) continue;
          const CoastVertex& p = vx[e.a];
          const CoastVertex& q = vx[e.b];
          if ((p.lat_deg > y) != (q.lat_deg > y)) {
            xs.push_back(p.lon_deg +
                         (y - p.lat_deg) * (q.lon_deg - p.lon_deg) / (q.lat_deg - p.lat_deg));
          }
        }
        std::sort(xs.begin(), xs.end());
        uint16_t* row = &dist_[size_t(r + 1) * W + 1];
        size_t k = 0;
        for (int c = c0; c < c1; ++c) {
          const double x = lon0_ + (c + 0.5) * dlon_ - shift;  // in the coastline's frame
          while (k < xs.size() && xs[k] < x) {
            land = !land;
            ++k;
          }
          row[c] = land ? 0 : kFar;
        }
      }
    }
  }

  // Coast cells: every cell a level-1 edge (straight in lon/lat) passes through, by the cell
  // boxes of pieces no longer than half a cell. The edge's great circle (SegmentCrossesLand's
  // reading of it) departs from that line by its bulge, which the clearance allows for.
  max_bulge_nm_ = 0;
  for (const CoastEdge& e : ed) {
    if (e.level != 1) continue;
    const CoastVertex& p = vx[e.a];
    const CoastVertex& q = vx[e.b];
    {
      const double len = HaversineNm({p.lat_deg, p.lon_deg}, {q.lat_deg, q.lon_deg});
      const double lat = std::min(89.0, std::max(std::fabs(p.lat_deg), std::fabs(q.lat_deg)));
      max_bulge_nm_ =
          std::max(max_bulge_nm_, len * len * std::tan(DegToRad(lat)) / (8 * kEarthRadiusNm));
    }
    ForEachEdgeCell(p, q, 1, [&](int r, int c) {
      const size_t bit = size_t(r) * cols_ + c;
      coast_bits_[bit / 64] |= uint64_t{1} << (bit % 64);
      dist_[size_t(r + 1) * W + c + 1] = 0;
    });
  }
  // The border ring: land unknown beyond the raster.
  for (int c = 0; c < W; ++c) dist_[c] = dist_[size_t(rows_ + 1) * W + c] = 0;
  for (int r = 0; r < rows_ + 2; ++r) dist_[size_t(r) * W] = dist_[size_t(r) * W + W - 1] = 0;
  coast_cells_ = 0;
  for (uint64_t w : coast_bits_) coast_cells_ += std::popcount(w);
  int64_t zero = 0;
  for (int r = 0; r < rows_; ++r) {
    const uint16_t* row = &dist_[size_t(r + 1) * W + 1];
    for (int c = 0; c < cols_; ++c) zero += row[c] == 0;
  }
  land_cells_ = zero - coast_cells_;
}

void LandMask::DistanceTransform() {
  // Spacings in nm: the east-west one at the most poleward latitude the arcs can reach.
  const double lat1 = lat0_ + rows_ * dlat_;
  const double pole = std::min(89.5, std::max(std::fabs(lat0_), std::fabs(lat1)) + kBulgeMarginDeg);
  const double eq = (lat0_ <= 0 && lat1 >= 0) ? 0.0 : std::min(std::fabs(lat0_), std::fabs(lat1));
  const double dy = dlat_ * 60.0;
  const double dx = dlon_ * 60.0 * std::cos(DegToRad(pole));
  const double dx_wide = dlon_ * 60.0 * std::cos(DegToRad(eq));
  unit_nm_ = std::max(dy, dx_wide) / 32.0;
  const auto wx = static_cast<uint16_t>(std::max(1.0, std::floor(dx / unit_nm_)));
  const auto wy = static_cast<uint16_t>(std::max(1.0, std::floor(dy / unit_nm_)));
  const auto wd = static_cast<uint16_t>(std::max(1.0, std::floor(std::hypot(dx, dy) / unit_nm_)));
  const double kappa = ChamferKappa(dx, dy, wx * unit_nm_, wy * unit_nm_, wd * unit_nm_);
  scale_ = unit_nm_ / kappa;
  diag_nm_ = std::hypot(dx_wide, dy) * 1.01 + 0.01 + 2 * max_bulge_nm_;

  const int W = cols_ + 2;
  auto relax = [](uint16_t cur, int cand) -> uint16_t {
    return cand < cur ? static_cast<uint16_t>(cand) : cur;
  };
  std::vector<uint16_t> tmp(W);
  for (int r = 1; r <= rows_; ++r) {  // forward: from the row above, then from the west
    uint16_t* d = &dist_[size_t(r) * W];
    const uint16_t* up = d - W;
    for (int c = 1; c <= cols_; ++c) {
      int v = d[c];
      v = std::min(v, up[c] + wy);
      v = std::min(v, up[c - 1] + wd);
      v = std::min(v, up[c + 1] + wd);
      tmp[c] = static_cast<uint16_t>(v);
    }
    for (int c = 1; c <= cols_; ++c) d[c] = relax(tmp[c], d[c - 1] + wx);
  }
  for (int r = rows_; r >= 1; --r) {  // backward: from the row below, then from the east
    uint16_t* d = &dist_[size_t(r) * W];
    const uint16_t* down = d + W;
    for (int c = 1; c <= cols_; ++c) {
      int v = d[c];
      v = std::min(v, down[c] + wy);
      v = std::min(v, down[c - 1] + wd);
      v = std::min(v, down[c + 1] + wd);
      tmp[c] = static_cast<uint16_t>(v);
    }
    for (int c = cols_; c >= 1; --c) d[c] = relax(tmp[c], d[c + 1] + wx);
  }
}

bool LandMask::Cell(const LatLon& p, int* row, int* col) const {
  const double y = (p.lat_deg - lat0_) * inv_dlat_;
  double x = p.lon_deg - lon0_;
  if (!(y >= 0 && y < rows_) || !std::isfinite(x)) return false;
  if (x < 0 || x >= 360) x = Wrap360(x);
  x *= inv_dlon_;
  if (!(x < cols_)) return false;
  *row = static_cast<int>(y);
  *col = static_cast<int>(x);
  return true;
}

bool LandMask::Contains(const LatLon& p) const {
  int r, c;
  return Cell(p, &r, &c);
}

bool LandMask::ContainsBox(const BoundingBox& box) const {
  const BoundingBox e = extent();
  if (box.lat_min_deg < e.lat_min_deg || box.lat_max_deg > e.lat_max_deg) return false;
  const double x0 = lon0_ + Wrap360(box.lon_min_deg - lon0_);
  return x0 + (box.lon_max_deg - box.lon_min_deg) <= e.lon_max_deg;
}

bool LandMask::IsLand(const LatLon& p) const {
  int r, c;
  if (!Cell(p, &r, &c)) return coast_->IsLand(p);
  if (dist_[size_t(r + 1) * (cols_ + 2) + c + 1] != 0) return false;
  const size_t bit = size_t(r) * cols_ + c;
  if ((coast_bits_[bit / 64] >> (bit % 64)) & 1) return coast_->IsLand(p);
  return true;
}

double LandMask::ClearanceNm(const LatLon& p) const {
  int r, c;
  if (!Cell(p, &r, &c)) return 0;
  const double d = dist_[size_t(r + 1) * (cols_ + 2) + c + 1] * scale_ - diag_nm_;
  return std::clamp(d, 0.0, kMaxClearanceNm);
}

bool LandMask::ArcIsClear(const LatLon& a, const LatLon& b, double length_nm) const {
  double clear = ClearanceNm(a);
  if (clear >= length_nm) return true;
  const Vec3 A = VecFromLatLon(a), B = VecFromLatLon(b);
  const Vec3 n = Cross(A, B);
  const double nn = std::sqrt(Dot(n, n));
  const double theta = std::atan2(nn, Dot(A, B));
  if (theta < 1e-12) return !coast_->IsLand(a);
  const Vec3 t = Cross(n, A);
  const double tn = std::sqrt(Dot(t, t));
  const Vec3 u = {t[0] / tn, t[1] / tn, t[2] / tn};
  const double len = theta * kEarthRadiusNm;
  auto point = [&](double s_nm) -> LatLon {
    if (s_nm >= len) return b;
    const double s = s_nm / kEarthRadiusNm;
    const double cs = std::cos(s), sn = std::sin(s);
    return LatLonFromVec({A[0] * cs + u[0] * sn, A[1] * cs + u[1] * sn, A[2] * cs + u[2] * sn});
  };
  const double exact_nm = 10.0 * cell_nm_;
  const double min_step = 2.0 * cell_nm_;
  // Invariant: the arc from a to `done` is known to be clear.
  double done = clear;
  LatLon p = point(done);
  while (done < len) {
    clear = ClearanceNm(p);
    if (clear >= len - done) return true;
    if (clear >= min_step) {
      done += clear;
      p = point(done);
      continue;
    }
    const double next = std::min(len, done + exact_nm);
    const LatLon q = point(next);
    if (coast_->SegmentCrossesLand(p, q)) return false;
    done = next;
    p = q;
  }
  return true;
}

StatusOr<LatLon> LandMask::NearestSea(const LatLon& p, double max_nm) const {
  if (std::isfinite(p.lat_deg) && std::isfinite(p.lon_deg) && !IsLand(p)) return p;
  return coast_->NearestSea(p, max_nm);
}

size_t LandMask::MemoryBytes() const {
  return sizeof(*this) + coast_bits_.capacity() * sizeof(uint64_t) +
         dist_.capacity() * sizeof(uint16_t) + WaterMemoryBytes();
}

}  // namespace wxroute
