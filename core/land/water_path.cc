#include "core/land/water_path.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <queue>
#include <utility>

#include "core/common/units.h"

namespace wxroute {
namespace {

constexpr double kUnreached = std::numeric_limits<double>::infinity();
constexpr int64_t kMaxNodes = 4'000'000;

// The arc a -> b stays off land (the exact test near the coast).
bool Clear(const LandMask& mask, const LatLon& a, const LatLon& b) {
  return mask.ArcIsClear(a, b, HaversineNm(a, b) * 1.0001 + 1e-9);
}

// The search's arguments within their bounds; the lattice's half side (nodes from the origin
// to an edge) in *half.
Status ValidateWaterSearch(const LandMask& mask, const LatLon& origin, double radius_nm,
                           double step_nm, const WaterSearchOptions& options, double* half) {
  const double min_clearance_nm = options.min_clearance_nm;
  if (!std::isfinite(origin.lat_deg) || !std::isfinite(origin.lon_deg) ||
      std::fabs(origin.lat_deg) > 80) {
    return InvalidArgument("a water path needs a finite origin within 80 degrees of the equator");
  }
  if (!std::isfinite(radius_nm) || radius_nm <= 0 || radius_nm > 1000) {
    return InvalidArgument("water path radius %g nm is not allowed; use (0, 1000] nm", radius_nm);
  }
  if (!std::isfinite(step_nm) || step_nm < 0.05 || step_nm > 50) {
    return InvalidArgument("water path step %g nm is not allowed; use 0.05 to 50 nm", step_nm);
  }
  if (!std::isfinite(min_clearance_nm) || min_clearance_nm < 0 || min_clearance_nm > 100) {
    return InvalidArgument("water path margin %g nm is not allowed; use 0 to 100 nm",
                           min_clearance_nm);
  }
  *half = std::ceil(radius_nm / step_nm);
  if ((2 * *half + 1) * (2 * *half + 1) > double(kMaxNodes)) {
    return InvalidArgument(
        "a water path over %g nm in %g nm steps needs %.0f lattice nodes; at most %d are allowed",
        radius_nm, step_nm, (2 * *half + 1) * (2 * *half + 1), kMaxNodes);
  }
  if (!mask.Contains(origin) || mask.IsLand(origin)) {
    return absl::FailedPreconditionError(
        absl::StrFormat("the water path's origin (%.4f, %.4f) is on land or outside the raster",
                        origin.lat_deg, origin.lon_deg));
  }
  return absl::OkStatus();
}

using QueueItem = std::pair<double, int32_t>;
using Queue = std::priority_queue<QueueItem, std::vector<QueueItem>, std::greater<QueueItem>>;

// The origin joined to every water node within `reach_nm` (and the radius) that a land-free
// arc reaches, nodes at most 20 steps off: `node(r, c)` is a node's position, `water(r, c)`
// whether it may be sailed.
template <typename NodeAt, typename Water>
void JoinOriginReach(const LandMask& mask, const LatLon& origin, double reach_nm, double radius_nm,
                     double step_nm, int half, int side, int32_t start, NodeAt&& node,
                     Water&& water, std::vector<double>* dist, std::vector<int32_t>* pred,
                     Queue* queue) {
  const int reach = std::min(20, static_cast<int>(reach_nm / step_nm));
  for (int dr = -reach; dr <= reach; ++dr) {
    for (int dc = -reach; dc <= reach; ++dc) {
      const int r = half + dr, c = half + dc;
      if ((dr == 0 && dc == 0) || r < 0 || c < 0 || r >= side || c >= side) continue;
      const LatLon q = node(r, c);
      const double d = HaversineNm(origin, q);
      if (d > reach_nm || d > radius_nm || !water(r, c) || !Clear(mask, origin, q)) continue;
      const int32_t j = r * side + c;
      if (d < (*dist)[size_t(j)]) {
        (*dist)[size_t(j)] = d;
        (*pred)[size_t(j)] = start;
        queue->push({d, j});
      }
    }
  }
}

}  // namespace

StatusOr<WaterSearch> WaterSearch::Run(const LandMask& mask, const LatLon& origin, double radius_nm,
                                       double step_nm, const WaterSearchOptions& options) {
  const double min_clearance_nm = options.min_clearance_nm;
  const double stop_clearance_nm = options.stop_clearance_nm;
  double half = 0;
  if (Status st = ValidateWaterSearch(mask, origin, radius_nm, step_nm, options, &half); !st.ok()) {
    return st;
  }
  WaterSearch s;
  s.mask_ = &mask;
  s.origin_ = origin;
  s.step_nm_ = step_nm;
  s.dlat_ = step_nm / 60.0;
  s.dlon_ = step_nm / (60.0 * std::cos(DegToRad(origin.lat_deg)));
  s.half_ = static_cast<int>(half);
  s.side_ = 2 * s.half_ + 1;
  const size_t count = size_t(s.side_) * s.side_;
  s.dist_.assign(count, kUnreached);
  s.pred_.assign(count, -1);
  // 0 unknown, 1 water, 2 land (or too near it, or outside the raster).
  std::vector<uint8_t> state(count, 0);
  auto water = [&](int r, int c) {
    uint8_t& st = state[size_t(r) * s.side_ + c];
    if (st == 0) {
      const LatLon p = s.Node(r, c);
      auto free = [&] {
        return HaversineNm(p, origin) <= options.free_radius_nm ||
               (options.target && HaversineNm(p, *options.target) <= options.free_radius_nm);
      };
      const bool ok = mask.Contains(p) && !mask.IsLand(p) &&
                      (min_clearance_nm <= 0 || mask.ClearanceNm(p) >= min_clearance_nm || free());
      st = ok ? 1 : 2;
    }
    return st == 1;
  };
  Queue queue;
  const int32_t start = s.half_ * s.side_ + s.half_;
  state[size_t(start)] = 1;
  s.dist_[size_t(start)] = 0;
  queue.push({0.0, start});
  std::vector<uint8_t> done(count, 0);
  if (std::isfinite(options.origin_reach_nm) && options.origin_reach_nm > 0) {
    JoinOriginReach(
        mask, origin, options.origin_reach_nm, radius_nm, step_nm, s.half_, s.side_, start,
        [&](int r, int c) { return s.Node(r, c); }, water, &s.dist_, &s.pred_, &queue);
  }
  static constexpr int kDr[8] = {-1, -1, -1, 0, 0, 1, 1, 1};
  static constexpr int kDc[8] = {-1, 0, 1, -1, 1, -1, 0, 1};
  // Edge lengths depend only on the row (and the direction).
  std::vector<double> edge_nm(size_t(s.side_) * 8);
  for (int r = 0; r < s.side_; ++r) {
    for (int e = 0; e < 8; ++e) {
      edge_nm[size_t(r) * 8 + e] =
          HaversineNm(s.Node(r, s.half_), s.Node(r + kDr[e], s.half_ + kDc[e]));
    }
  }
  double stop_at = std::numeric_limits<double>::infinity();
  while (!queue.empty()) {
    const auto [d, i] = queue.top();
    queue.pop();
    if (done[size_t(i)] || d > s.dist_[size_t(i)]) continue;
    if (d > stop_at) break;
    done[size_t(i)] = 1;
    s.order_.push_back(i);
    const int r = i / s.side_, c = i % s.side_;
    const LatLon p = s.Node(r, c);
    if (stop_clearance_nm > 0 && stop_at == std::numeric_limits<double>::infinity() &&
        mask.ClearanceNm(p) >= stop_clearance_nm) {
      stop_at = 1.5 * d + 2 * step_nm;
    }
    for (int e = 0; e < 8; ++e) {
      const int nr = r + kDr[e], nc = c + kDc[e];
      if (nr < 0 || nc < 0 || nr >= s.side_ || nc >= s.side_) continue;
      const int32_t j = nr * s.side_ + nc;
      if (done[size_t(j)] || !water(nr, nc)) continue;
      const LatLon q = s.Node(nr, nc);
      const double nd = d + edge_nm[size_t(r) * 8 + e];
      if (nd >= s.dist_[size_t(j)] || nd > radius_nm) continue;
      if (!Clear(mask, p, q)) continue;
      s.dist_[size_t(j)] = nd;
      s.pred_[size_t(j)] = i;
      queue.push({nd, j});
    }
  }
  s.settled_ = static_cast<int64_t>(s.order_.size());
  return s;
}

LatLon WaterSearch::Node(int r, int c) const {
  return {origin_.lat_deg + (r - half_) * dlat_, origin_.lon_deg + (c - half_) * dlon_};
}

std::vector<LatLon> WaterSearch::Smooth(int64_t end, const std::optional<LatLon>& last) const {
  std::vector<LatLon> raw;
  for (int64_t i = end; i >= 0; i = pred_[size_t(i)]) {
    raw.push_back(Node(static_cast<int>(i / side_), static_cast<int>(i % side_)));
  }
  std::reverse(raw.begin(), raw.end());
  raw.front() = origin_;  // the origin's node is the origin itself, bit for bit
  if (last) raw.push_back(*last);
  return SmoothByLineOfSight(*mask_, raw);
}

std::optional<std::vector<LatLon>> WaterSearch::PathOut(double clearance_nm,
                                                        const LatLon& toward) const {
  double best = std::numeric_limits<double>::infinity();
  int64_t best_i = -1;
  for (int32_t i : order_) {
    const LatLon p = Node(i / side_, i % side_);
    if (mask_->ClearanceNm(p) < clearance_nm) continue;
    const double score = dist_[size_t(i)] + HaversineNm(p, toward);
    if (score < best) {
      best = score;
      best_i = i;
    }
  }
  if (best_i < 0) return std::nullopt;
  return Smooth(best_i, std::nullopt);
}

std::optional<std::vector<LatLon>> WaterSearch::PathTo(const LatLon& target) const {
  double best = std::numeric_limits<double>::infinity();
  int64_t best_i = -1;
  for (int32_t i : order_) {
    const LatLon p = Node(i / side_, i % side_);
    const double d = HaversineNm(p, target);
    if (d > 2.5 * step_nm_) continue;
    const double score = dist_[size_t(i)] + d;
    if (score < best && Clear(*mask_, p, target)) {
      best = score;
      best_i = i;
    }
  }
  if (best_i < 0) return std::nullopt;
  return Smooth(best_i, target);
}

std::vector<LatLon> SmoothByLineOfSight(const LandMask& mask, const std::vector<LatLon>& points) {
  if (points.size() <= 2) return points;
  std::vector<LatLon> out = {points.front()};
  size_t i = 0;
  while (i + 1 < points.size()) {
    // The farthest later point in sight of point i (the next one always is: the search's edges
    // are clear).
    size_t j = points.size() - 1;
    while (j > i + 1 && !Clear(mask, points[i], points[j])) --j;
    out.push_back(points[j]);
    i = j;
  }
  return out;
}

}  // namespace wxroute
