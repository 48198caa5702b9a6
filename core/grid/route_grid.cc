#include "core/grid/route_grid.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <utility>

#include "core/common/units.h"

namespace wxroute {
namespace {

Vec3 Cross(const Vec3& a, const Vec3& b) {
  return {a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0]};
}

Vec3 Normalized(const Vec3& a) {
  const double len = std::sqrt(a[0] * a[0] + a[1] * a[1] + a[2] * a[2]);
  return {a[0] / len, a[1] / len, a[2] / len};
}

constexpr double kInfinity = std::numeric_limits<double>::infinity();

// At most 4097 x 4097 entries in the arc tables (512 MiB).
constexpr int64_t kMaxTableEntries = int64_t{4097} * 4097;

// Largest cross-track angle allowed, so the lattice stays clear of the frame pole.
constexpr double kMaxCrossTrackDeg = 80.0;

}  // namespace

Status ValidatePosition(const LatLon& p, const char* what) {
  if (!std::isfinite(p.lat_deg) || !std::isfinite(p.lon_deg)) {
    return InvalidArgument(
        "%s position (%g, %g) is not finite; latitude must be in [-90, 90] "
        "and longitude in [-180, 360] degrees",
        what, p.lat_deg, p.lon_deg);
  }
  if (p.lat_deg < -90 || p.lat_deg > 90) {
    return InvalidArgument("%s latitude %g is out of range; allowed: -90 to 90 degrees", what,
                           p.lat_deg);
  }
  if (p.lon_deg < -180 || p.lon_deg > 360) {
    return InvalidArgument("%s longitude %g is out of range; allowed: -180 to 360 degrees", what,
                           p.lon_deg);
  }
  return absl::OkStatus();
}

Status ValidateBoundingBox(const BoundingBox& b, const char* what) {
  for (auto [name, value] :
       {std::pair{"south latitude", b.lat_min_deg}, std::pair{"north latitude", b.lat_max_deg},
        std::pair{"west longitude", b.lon_min_deg}, std::pair{"east longitude", b.lon_max_deg}}) {
    if (!std::isfinite(value)) {
      return InvalidArgument("%s %s %g is not a number; give finite degrees", what, name, value);
    }
  }
  if (b.lat_min_deg < -90 || b.lat_min_deg > 90) {
    return InvalidArgument("%s south latitude %g is out of range; allowed: -90..90 degrees", what,
                           b.lat_min_deg);
  }
  if (b.lat_max_deg < -90 || b.lat_max_deg > 90) {
    return InvalidArgument("%s north latitude %g is out of range; allowed: -90..90 degrees", what,
                           b.lat_max_deg);
  }
  if (!(b.lat_min_deg < b.lat_max_deg)) {
    return InvalidArgument(
        "%s south latitude %g is not south of its north latitude %g; south < north is required",
        what, b.lat_min_deg, b.lat_max_deg);
  }
  if (b.lon_min_deg < -360 || b.lon_min_deg > 360) {
    return InvalidArgument(
        "%s west longitude %g is out of range; allowed: -360..360 degrees (a box across the "
        "antimeridian runs past it, e.g. 170..190)",
        what, b.lon_min_deg);
  }
  if (!(b.lon_min_deg < b.lon_max_deg)) {
    return InvalidArgument(
        "%s west longitude %g is not west of its east longitude %g; west < east is required (a "
        "box across the antimeridian runs past it: give the east edge plus 360, e.g. 170..190)",
        what, b.lon_min_deg, b.lon_max_deg);
  }
  if (b.lon_max_deg - b.lon_min_deg > 360) {
    return InvalidArgument(
        "%s is %g degrees of longitude wide (%g..%g); at most 360 (the whole globe) is allowed",
        what, b.lon_max_deg - b.lon_min_deg, b.lon_min_deg, b.lon_max_deg);
  }
  return absl::OkStatus();
}

const char* LatticeName(Lattice lattice) {
  return lattice == Lattice::kPaper ? "paper" : "converging";
}

double RouteGrid::NodeSpacingNm(Lattice lattice, double dn_nm) {
  if (lattice == Lattice::kPaper) return dn_nm;
  return dn_nm / (kConvergingK0 * std::sqrt(kConvergingRefDnNm / dn_nm));
}

namespace {

// floor(x) as an int, saturated at 1e9 (x >= 0).
int SaturatedFloor(double x) { return x > 1e9 ? 1'000'000'000 : static_cast<int>(std::floor(x)); }

}  // namespace

GridDimensions RouteGrid::Dimensions(double route_nm, double dn_nm,
                                     std::optional<double> half_width_nm, Lattice lattice,
                                     double cone_max_deg) {
  GridDimensions d;
  const double n = std::max(1.0, std::round(route_nm / dn_nm));
  d.ranks = n > 1e9 ? 1'000'000'000 : static_cast<int>(n);
  d.node_spacing_nm = NodeSpacingNm(lattice, dn_nm);
  const int paper_m = (d.ranks % 2 == 1) ? d.ranks : d.ranks + 1;
  if (lattice == Lattice::kPaper) {
    if (half_width_nm) {
      const double half = std::floor(*half_width_nm / dn_nm);
      d.nodes_per_rank = half > 1e9 ? 1'000'000'001 : 2 * static_cast<int>(half) + 1;
    } else {
      d.nodes_per_rank = paper_m;
    }
    d.cone_half_nodes = d.nodes_per_rank - 1;
    return d;
  }
  // The paper's half-width unless the spec sets one; the 1e-12 keeps exact multiples of delta
  // (d_n = 10: delta = 2.5 nm) from rounding down.
  const double half_nm = half_width_nm ? *half_width_nm : (paper_m - 1) / 2 * dn_nm;
  const int half = SaturatedFloor(half_nm / d.node_spacing_nm * (1 + 1e-12));
  d.nodes_per_rank = half >= 500'000'000 ? 1'000'000'001 : 2 * half + 1;
  const double rank_spacing_nm = route_nm / (double(d.ranks) + 1);
  const double w = std::tan(DegToRad(cone_max_deg)) * rank_spacing_nm / d.node_spacing_nm;
  d.cone_half_nodes = std::min(SaturatedFloor(w * (1 + 1e-12)), d.nodes_per_rank - 1);
  return d;
}

int64_t RouteGrid::ArcCount(int ranks, int nodes_per_rank, int cone_half_nodes) {
  if (ranks < 1 || nodes_per_rank < 1) return 0;
  auto mul = [](int64_t a, int64_t b) {
    int64_t r;
    return __builtin_mul_overflow(a, b, &r) ? INT64_MAX : r;
  };
  auto add = [](int64_t a, int64_t b) {
    int64_t r;
    return __builtin_add_overflow(a, b, &r) ? INT64_MAX : r;
  };
  const int64_t m = nodes_per_rank;
  const int64_t w = std::clamp<int64_t>(cone_half_nodes, 0, m - 1);
  // Row i reaches min(m-1, i+w) - max(0, i-w) + 1 nodes; the rows near either edge lose
  // 1 + 2 + ... + w between them on each side. m, w <= 2^31, so the row sum fits.
  const int64_t per_rank = m * (2 * w + 1) - w * (w + 1);
  return add(2 * m, mul(int64_t{ranks} - 1, per_rank));
}

int64_t RouteGrid::TableEntries(int nodes_per_rank, int cone_half_nodes) {
  if (nodes_per_rank < 1) return 0;
  const int64_t stride =
      std::min<int64_t>(nodes_per_rank, 2 * int64_t{std::max(0, cone_half_nodes)} + 1);
  return int64_t{nodes_per_rank} * stride;
}

StatusOr<GridPlan> RouteGrid::Plan(const GridSpec& spec) {
  if (Status s = ValidatePosition(spec.start, "start"); !s.ok()) return s;
  if (Status s = ValidatePosition(spec.finish, "finish"); !s.ok()) return s;
  if (!std::isfinite(spec.dn_nm) || spec.dn_nm <= 0) {
    return InvalidArgument("grid spacing d_n = %g nm is not allowed; it must be a number > 0 nm",
                           spec.dn_nm);
  }
  if (spec.half_width_nm && (!std::isfinite(*spec.half_width_nm) || *spec.half_width_nm <= 0)) {
    return InvalidArgument("half-width %g nm is not allowed; it must be a number > 0 nm",
                           *spec.half_width_nm);
  }
  if (spec.max_arcs <= 0) {
    return InvalidArgument("arc budget %d is not allowed; it must be > 0", spec.max_arcs);
  }
  if (spec.lattice != Lattice::kPaper && spec.lattice != Lattice::kConverging) {
    return InvalidArgument("lattice %d is not allowed; use paper or converging",
                           static_cast<int>(spec.lattice));
  }
  if (!std::isfinite(spec.cone_max_deg) || spec.cone_max_deg < 30 || spec.cone_max_deg > 85) {
    return InvalidArgument(
        "cone half-angle %g degrees is not allowed; use 30 to 85 degrees off the track",
        spec.cone_max_deg);
  }
  const double route_nm = HaversineNm(spec.start, spec.finish);
  if (route_nm < 1e-3) {
    return InvalidArgument(
        "start and finish are the same point (%.6f, %.6f); they must be at least 0.001 nm apart",
        spec.start.lat_deg, spec.start.lon_deg);
  }
  const double route_angle = route_nm / kEarthRadiusNm;
  if (route_angle > DegToRad(179.0)) {
    return InvalidArgument(
        "start and finish are %.1f nm apart, nearly antipodal: the great circle between them is "
        "not unique; routes must be shorter than 179 degrees of arc (%.0f nm), so add a "
        "waypoint",
        route_nm, DegToRad(179.0) * kEarthRadiusNm);
  }

  auto dims = [&](double dn) {
    return Dimensions(route_nm, dn, spec.half_width_nm, spec.lattice, spec.cone_max_deg);
  };
  const GridDimensions dim = dims(spec.dn_nm);
  const int n = dim.ranks, m = dim.nodes_per_rank, w = dim.cone_half_nodes;
  const double delta_nm = dim.node_spacing_nm;
  const double max_cross_nm = DegToRad(kMaxCrossTrackDeg) * kEarthRadiusNm;
  if ((m - 1) / 2.0 * delta_nm > max_cross_nm) {
    return InvalidArgument(
        "the lattice would reach %.0f nm off the track; at most %.0f nm (80 degrees) is allowed: "
        "set a smaller half-width",
        (m - 1) / 2.0 * delta_nm, max_cross_nm);
  }
  // Work and memory: the arcs, and also the nodes and the table entries (32 bytes each, at most
  // 4097^2 of them): a single rank or a narrow cone has few arcs but may still have many nodes
  // or large tables.
  const int64_t table_budget = std::min(spec.max_arcs, kMaxTableEntries);
  auto over_budget = [&](const GridDimensions& d) {
    const int64_t nodes = int64_t{d.ranks} * d.nodes_per_rank;
    return ArcCount(d.ranks, d.nodes_per_rank, d.cone_half_nodes) > spec.max_arcs ||
           nodes > spec.max_arcs ||
           TableEntries(d.nodes_per_rank, d.cone_half_nodes) > table_budget;
  };
  if (over_budget(dim)) {
    // Smallest d_n whose lattice fits the budget (the counts fall as d_n grows, in steps).
    double lo = spec.dn_nm, hi = std::max(spec.dn_nm * 2, route_nm);
    for (int it = 0; it < 100; ++it) {
      const double mid = 0.5 * (lo + hi);
      if (over_budget(dims(mid)))
        lo = mid;
      else
        hi = mid;
    }
    double fits = std::ceil(hi * 100.0) / 100.0;
    for (int it = 0; it < 100 && over_budget(dims(fits)); ++it) fits += 0.01;
    // The exact counts in floating point: a saturated integer would print as 9.2e18.
    const double rows = double(m) * (2.0 * std::min(w, m - 1) + 1) -
                        double(std::min(w, m - 1)) * (double(std::min(w, m - 1)) + 1);
    const double exact = 2.0 * m + (double(n) - 1.0) * rows;
    const double table = double(m) * double(TableEntries(m, w) / std::max(1, m));
    return absl::ResourceExhaustedError(absl::StrFormat(
        "a %s grid at d_n = %g nm over %.1f nm has %d ranks x %d nodes = %.4g arcs, %.4g nodes "
        "and %.4g arc-table entries, over the budget of %d arcs (and nodes) and %d table "
        "entries; the smallest d_n that fits is %.2f nm",
        LatticeName(spec.lattice), spec.dn_nm, route_nm, n, m, exact, double(n) * double(m), table,
        spec.max_arcs, table_budget, fits));
  }
  GridPlan plan;
  plan.route_nm = route_nm;
  plan.ranks = n;
  plan.nodes_per_rank = m;
  plan.cone_half_nodes = w;
  plan.node_spacing_nm = delta_nm;
  plan.arcs = ArcCount(n, m, w);
  plan.table_entries = TableEntries(m, w);
  return plan;
}

namespace {

// Wrap360 and Wrap180 (core/common/units.h) bit for bit, skipping fmod where the angle is
// already in range (fmod(x, 360) is x exactly for 0 <= x < 360); and LatLonFromVec with them.
// Three per node, they cost as much as a third of the trigonometry.
double QuickWrap360(double deg) { return deg >= 0 && deg < 360.0 ? deg : Wrap360(deg); }
double QuickWrap180(double deg) { return QuickWrap360(deg + 180.0) - 180.0; }
LatLon QuickLatLonFromVec(const Vec3& v) {
  const double horizontal = std::hypot(v[0], v[1]);
  return {RadToDeg(std::atan2(v[2], horizontal)), QuickWrap180(RadToDeg(std::atan2(v[1], v[0])))};
}

// The route frame (e1 = S, pole = S x F normalised, e2 = pole x e1 pointing from S towards F),
// the rank and node spacings as angles, and cos / sin of every node's cross-track angle.
struct Frame {
  Vec3 e1, e2, pole;
  double da = 0, dc = 0;
  std::vector<double> cos_c, sin_c;
};

Frame MakeFrame(const GridSpec& spec, double route_angle, int n, int m, double delta_nm) {
  Frame f;
  f.e1 = VecFromLatLon(spec.start);
  f.pole = Normalized(Cross(f.e1, VecFromLatLon(spec.finish)));
  f.e2 = Cross(f.pole, f.e1);
  f.da = route_angle / (n + 1);
  f.dc = delta_nm / kEarthRadiusNm;
  const int centre = (m - 1) / 2;
  f.cos_c.resize(m);
  f.sin_c.resize(m);
  for (int j = 0; j < m; ++j) {
    const double c = (j - centre) * f.dc;
    f.cos_c[j] = std::cos(c);
    f.sin_c[j] = std::sin(c);
  }
  return f;
}

// Node j of the rank at frame longitude a (ca = cos a, sa = sin a), as a unit vector.
Vec3 NodeVec(const Frame& f, double ca, double sa, int j) {
  const double cc = f.cos_c[j], sc = f.sin_c[j];
  return {cc * (ca * f.e1[0] + sa * f.e2[0]) + sc * f.pole[0],
          cc * (ca * f.e1[1] + sa * f.e2[1]) + sc * f.pole[1],
          cc * (ca * f.e1[2] + sa * f.e2[2]) + sc * f.pole[2]};
}

// The bounding box of S and F; Extend adds a node (longitudes unwrapped around S).
BoundingBox StartBox(const GridSpec& spec);
void Extend(const GridSpec& spec, const LatLon& p, BoundingBox* box) {
  box->lat_min_deg = std::min(box->lat_min_deg, p.lat_deg);
  box->lat_max_deg = std::max(box->lat_max_deg, p.lat_deg);
  const double lon = spec.start.lon_deg + QuickWrap180(p.lon_deg - spec.start.lon_deg);
  box->lon_min_deg = std::min(box->lon_min_deg, lon);
  box->lon_max_deg = std::max(box->lon_max_deg, lon);
}
BoundingBox StartBox(const GridSpec& spec) {
  BoundingBox box{spec.start.lat_deg, spec.start.lat_deg, spec.start.lon_deg, spec.start.lon_deg};
  Extend(spec, spec.finish, &box);
  return box;
}

}  // namespace

StatusOr<std::shared_ptr<const RouteGrid>> RouteGrid::Build(const GridSpec& spec) {
  auto plan = Plan(spec);
  if (!plan.ok()) return plan.status();
  const double route_nm = plan->route_nm;
  const double route_angle = route_nm / kEarthRadiusNm;
  const int n = plan->ranks, m = plan->nodes_per_rank, w = plan->cone_half_nodes;
  const double delta_nm = plan->node_spacing_nm;

  auto grid = std::shared_ptr<RouteGrid>(new RouteGrid());
  grid->spec_ = spec;
  grid->n_ = n;
  grid->m_ = m;
  grid->w_ = w;
  grid->stride_ = static_cast<int>(TableEntries(m, w) / m);
  grid->node_spacing_nm_ = delta_nm;
  grid->route_nm_ = route_nm;
  grid->rank_spacing_nm_ = route_nm / (n + 1);

  const Frame f = MakeFrame(spec, route_angle, n, m, delta_nm);
  const LatLon pole_ll = LatLonFromVec(f.pole);
  const double da = f.da;
  const double dc = f.dc;
  const int centre = (m - 1) / 2;
  const Vec3& P = f.pole;

  grid->nodes_.resize(size_t(n) * m);
  grid->north_offset_deg_.resize(size_t(n) * m);
  BoundingBox box = StartBox(spec);
  for (int k = 0; k < n; ++k) {
    const double a = (k + 1) * da;
    const double ca = std::cos(a), sa = std::sin(a);
    for (int j = 0; j < m; ++j) {
      const Vec3 v = NodeVec(f, ca, sa, j);
      const LatLon p = QuickLatLonFromVec(v);
      grid->nodes_[grid->Index(k, j)] = p;
      // North offset: the initial bearing from the node to the frame pole P, from the vectors
      // (east E = (-y, x, 0) / h and north N = (-z x, -z y, h^2) / h at v, h = |(x, y)|; the
      // common 1 / h cancels in atan2): one atan2 instead of InitialBearingDeg's atan2 and two
      // sincos; the two agree to ~1e-14 degrees (grid_test).
      const double h2 = v[0] * v[0] + v[1] * v[1];
      const double east = P[1] * v[0] - P[0] * v[1];
      const double north = P[2] * h2 - v[2] * (P[0] * v[0] + P[1] * v[1]);
      grid->north_offset_deg_[grid->Index(k, j)] = QuickWrap360(RadToDeg(std::atan2(east, north)));
      Extend(spec, p, &box);
    }
  }
  grid->bbox_ = box;
  grid->start_north_offset_deg_ = InitialBearingDeg(spec.start, pole_ll);

  // Arc tables in frame coordinates: node i at (c_i, 0), node j at (c_j, da).
  const size_t mm = size_t(m) * grid->stride_;
  grid->distance_nm_.resize(mm);
  grid->frame_bearing_deg_.resize(mm);
  grid->frame_bearing_sin_.resize(mm);
  grid->frame_bearing_cos_.resize(mm);
  const double dn_deg = RadToDeg(dc);
  const double da_deg = RadToDeg(da);
  for (int i = 0; i < m; ++i) {
    const LatLon from{(i - centre) * dn_deg, 0.0};
    for (int j = grid->arc_lo(i); j <= grid->arc_hi(i); ++j) {
      const LatLon to{(j - centre) * dn_deg, da_deg};
      const size_t idx = grid->ArcEntry(i, j);
      const double brg = InitialBearingDeg(from, to);
      grid->distance_nm_[idx] = HaversineNm(from, to);
      grid->frame_bearing_deg_[idx] = brg;
      grid->frame_bearing_sin_[idx] = std::sin(DegToRad(brg));
      grid->frame_bearing_cos_[idx] = std::cos(DegToRad(brg));
    }
  }
  // S (frame (0, 0)) to every node of rank 1, every node of rank n to F (frame (0, da) seen
  // from rank n): the same geometry as the centre row and column of a full table.
  for (auto* t : {grid->start_, grid->finish_}) {
    for (int q = 0; q < 4; ++q) t[q].resize(m);
  }
  for (int j = 0; j < m; ++j) {
    const LatLon node_at_0{(j - centre) * dn_deg, 0.0}, node_at_da{(j - centre) * dn_deg, da_deg};
    const LatLon s_at_0{(centre - centre) * dn_deg, 0.0},
        f_at_da{(centre - centre) * dn_deg, da_deg};
    const double bs = InitialBearingDeg(s_at_0, node_at_da);
    grid->start_[0][j] = HaversineNm(s_at_0, node_at_da);
    grid->start_[1][j] = bs;
    grid->start_[2][j] = std::sin(DegToRad(bs));
    grid->start_[3][j] = std::cos(DegToRad(bs));
    const double bf = InitialBearingDeg(node_at_0, f_at_da);
    grid->finish_[0][j] = HaversineNm(node_at_0, f_at_da);
    grid->finish_[1][j] = bf;
    grid->finish_[2][j] = std::sin(DegToRad(bf));
    grid->finish_[3][j] = std::cos(DegToRad(bf));
  }
  return std::shared_ptr<const RouteGrid>(std::move(grid));
}

StatusOr<BoundingBox> RouteGrid::BoundingBoxFor(const GridSpec& spec) {
  auto plan = Plan(spec);
  if (!plan.ok()) return plan.status();
  const int n = plan->ranks, m = plan->nodes_per_rank;
  const Frame f = MakeFrame(spec, plan->route_nm / kEarthRadiusNm, n, m, plan->node_spacing_nm);
  BoundingBox box = StartBox(spec);
  // Build extends the box by LatLonFromVec of every node. Latitude grows with the node vector's
  // z and the longitude unwrapped around S with the angle of (x, y) from S's meridian, which
  // the pseudo-angle below orders without trigonometry. Nodes further than kTie from the
  // extremes of these cannot be extreme after rounding (the conversions err by ~1e-15), so only
  // the rest are converted. Near the poles or S's antimeridian the pseudo-angle cannot order
  // the longitudes (they wrap), and every node is converted.
  constexpr double kTie = 1e-9;
  const double s_rad = DegToRad(spec.start.lon_deg);
  const double cs = std::cos(s_rad), ss = std::sin(s_rad);
  auto pseudo_angle = [&](const Vec3& v, bool* ambiguous) {
    const double x = v[0] * cs + v[1] * ss, y = v[1] * cs - v[0] * ss;
    const double r = std::fabs(x) + std::fabs(y);
    if (r < 1e-3) {
      *ambiguous = true;
      return 0.0;
    }
    double p = y / r;  // in [-1, 1] for x >= 0; (1, 2] and [-2, -1) behind
    if (x < 0) p = y >= 0 ? 2 - p : -2 - p;
    if (std::fabs(p) > 2 - 1e-6) *ambiguous = true;
    return p;
  };
  double z_lo = kInfinity, z_hi = -kInfinity, p_lo = kInfinity, p_hi = -kInfinity;
  bool ambiguous = false;
  auto each_node = [&](auto&& fn) {
    for (int k = 0; k < n; ++k) {
      const double a = (k + 1) * f.da;
      const double ca = std::cos(a), sa = std::sin(a);
      for (int j = 0; j < m; ++j) fn(NodeVec(f, ca, sa, j));
    }
  };
  each_node([&](const Vec3& v) {
    z_lo = std::min(z_lo, v[2]);
    z_hi = std::max(z_hi, v[2]);
    const double p = pseudo_angle(v, &ambiguous);
    p_lo = std::min(p_lo, p);
    p_hi = std::max(p_hi, p);
  });
  each_node([&](const Vec3& v) {
    bool unused = false;
    const double p = ambiguous ? 0.0 : pseudo_angle(v, &unused);
    if (ambiguous || v[2] <= z_lo + kTie || v[2] >= z_hi - kTie || p <= p_lo + kTie ||
        p >= p_hi - kTie) {
      Extend(spec, QuickLatLonFromVec(v), &box);
    }
  });
  return box;
}

size_t RouteGrid::MemoryBytes() const {
  return sizeof(*this) + nodes_.capacity() * sizeof(LatLon) +
         (north_offset_deg_.capacity() + distance_nm_.capacity() + frame_bearing_deg_.capacity() +
          frame_bearing_sin_.capacity() + frame_bearing_cos_.capacity() + 8 * size_t(m_)) *
             sizeof(double);
}

}  // namespace wxroute
